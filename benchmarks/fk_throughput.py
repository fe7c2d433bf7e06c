"""FK throughput of the batched evaluation (TCP positions/s) against a per-sample PyBullet loop.

The evaluation sends every predicted joint vector through the arm's pytorch-kinematics chain in one
batch; the alternative is to set the joints of a PyBullet body and read the tcp link, one at a time.

    python benchmarks/fk_throughput.py [--n 20000]
"""
from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from workbench.arm import JOINT_NAMES, load_arm, tcp_positions
from workbench.bullet import connect
from workbench.urdf import ARM, urdf_path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20000)
    a = ap.parse_args()
    arm = load_arm()
    q = np.random.default_rng(0).uniform(arm.lower, arm.upper, size=(a.n, 6))
    tcp_positions(q[:10])                                    # build the chain once
    t0 = time.perf_counter()
    batched = tcp_positions(torch.from_numpy(q)).numpy()
    t_batch = time.perf_counter() - t0

    bc = connect()
    body = bc.loadURDF(str(urdf_path(ARM)), useFixedBase=True)
    joints = {bc.getJointInfo(body, i)[1].decode(): i for i in range(bc.getNumJoints(body))}
    links = {bc.getJointInfo(body, i)[12].decode(): i for i in range(bc.getNumJoints(body))}
    m = min(a.n, 5000)
    t0 = time.perf_counter()
    loop = []
    for row in q[:m]:
        for name, v in zip(JOINT_NAMES, row):
            bc.resetJointState(body, joints[name], float(v))
        loop.append(bc.getLinkState(body, links["tcp"], computeForwardKinematics=True)[4])
    t_loop = time.perf_counter() - t0
    err = np.abs(np.array(loop) - batched[:m]).max()
    rb, rl = a.n / t_batch, m / t_loop
    print(f"batched pytorch-kinematics: {rb:,.0f} TCP/s ({a.n} in {t_batch:.3f} s)")
    print(f"per-sample PyBullet loop:   {rl:,.0f} TCP/s ({m} in {t_loop:.3f} s)")
    print(f"ratio: {rb / rl:.1f}x; max difference {err:.2e} m")


if __name__ == "__main__":
    main()
