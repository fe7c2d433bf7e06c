"""The coffee-maker world in PyBullet: table, arm, cups, spoons, distractors and the fixed cameras.

One `World` per process; `build(spec)` resets the simulation, so a demo never depends on the one
before it in the same worker (that is what makes output independent of the number of workers).
"""
from __future__ import annotations

import contextlib
import weakref

import numpy as np

from workbench import perturb, water
from workbench.arm import JOINT_NAMES, TCP_LINK, load_arm
from workbench.bullet import connect, p, quiet_fds
from workbench.cameras import DEFAULT_CAMERAS, depth_key, image_key, linear_depth, pybullet_matrices
from workbench.constants import PHYSICS_HZ
from workbench.render import DEFAULT_RENDERER, EGL_WARM_FRAMES, load_egl, resolve
from workbench.scenes.catalogue import Catalogue, CupSpec, Light
from workbench.tasks import get_task
from workbench.tasks.base import SceneSpec
from workbench.urdf import ARM, urdf_path

GRIPPER_LINKS = ("gripper", "jaw", TCP_LINK)
# The backdrop the background factor colours (visual only), where the renderer's white shows round the table:
# (centre xyz, size xyz) of a floor below the table and of four walls around it, metres.
FLOOR = ((0.0, 0.0, -0.76), (8.0, 8.0, 0.02))
WALLS = (((-1.2, 0.0, 0.5), (0.02, 8.0, 2.6)), ((0.0, 1.5, 0.5), (8.0, 0.02, 2.6)),
         ((0.0, -1.5, 0.5), (8.0, 0.02, 2.6)), ((1.8, 0.0, 0.5), (0.02, 8.0, 2.6)))


class World:
    """A headless PyBullet world that builds a `SceneSpec` and renders its fixed cameras (agentview: the paper's)."""

    def __init__(self, cat: Catalogue, resolution: tuple[int, int] = (640, 480), depth: bool = False,
                 cameras: tuple[str, ...] = DEFAULT_CAMERAS, renderer: str = DEFAULT_RENDERER):
        self.cat = cat
        self.width, self.height = resolution
        self.depth = depth
        self.cameras = tuple(cameras)
        self.bc = connect()
        self.renderer = resolve(renderer, resolution)   # tiny or egl, for this world's life (render.py)
        self.gl_renderer = load_egl(self.bc) if self.renderer == "egl" else None
        self._quiet_frames = self.gl_renderer is not None  # the plug-in names its GL vendor at frames of new scenes
        if self.gl_renderer:                             # ... and says goodbye at exit, closed or not
            weakref.finalize(self, _disconnect, self.bc)
        self.nominal = {c: pybullet_matrices(cat.cameras[c], self.width, self.height) for c in self.cameras}
        self.matrices = dict(self.nominal)
        self.light = cat.light.render_args()
        self.views = cat.cameras                # every camera as this build renders it (perturb's camera moves them)
        self.perturbation: perturb.Perturbation | None = None
        self.frame = 0                        # frames rendered since the build (a sensor's noise is drawn per frame)
        self._textures: dict[tuple, str] = {}  # a generated table pattern's file, by what it shows
        self._texture_dir: str | None = None
        self.arm_spec = load_arm()
        self.arm = -1
        self.bodies: list[int] = []          # spec.objects order, then the held object
        self.held_constraint: int | None = None
        self.held_body: int | None = None     # what the gripper holds (a held object, or a grasped spoon)
        self.particles: list[int] = []        # the pour's water, once it is poured (water.py)
        self.waiting: list[int] = []          # ... and before, where it waits
        self.decor: list[tuple[int, tuple, tuple]] = []   # what perturb's decor looks like (`_decor`)
        self._flag = p.ER_BULLET_HARDWARE_OPENGL if self.renderer == "egl" else p.ER_TINY_RENDERER

    # --- building -------------------------------------------------------------------------------
    def build(self, spec: SceneSpec, perturbation: perturb.Perturbation | None = None) -> None:
        """The scene of `spec`, looking as `perturbation` says (perturb.py; None: as the catalogue says)."""
        bc = self.bc
        bc.resetSimulation()
        bc.setGravity(0, 0, -9.81)
        bc.setTimeStep(1.0 / PHYSICS_HZ)
        self.table = bc.loadURDF(str(urdf_path("table.urdf")), useFixedBase=True)
        self.arm = bc.loadURDF(str(urdf_path(ARM)), useFixedBase=True, flags=p.URDF_USE_INERTIA_FROM_FILE)
        self._index_links()
        self.bodies = []
        self.particles = []
        free = get_task(spec.task).free_roles
        for obj in spec.objects:
            quat = bc.getQuaternionFromEuler((0, 0, obj.yaw))
            fixed = obj.role not in free         # the task's say: the other cup and the distractors stand still
            body = bc.loadURDF(str(urdf_path(obj.urdf)), obj.xyz, quat, useFixedBase=fixed)
            bc.changeDynamics(body, -1, lateralFriction=1.0)
            self.bodies.append(body)
        self.reset_joints(np.array(spec.home))
        self.held_constraint = None
        self.held_body = None
        if spec.held is not None:
            pos, orn = self.tcp_pose()
            rel = bc.getQuaternionFromEuler(spec.held.offset_rpy)
            wpos, worn = bc.multiplyTransforms(pos, orn, spec.held.offset_xyz, rel)
            body = bc.loadURDF(str(urdf_path(spec.held.urdf)), wpos, worn)
            self.bodies.append(body)
            self.attach(body)
        self.waiting = []                     # the water, made with the scene, until it is poured (water.make)
        if spec.held is not None and get_task(spec.task).pours_water and self.cat.particles.mode == "particles":
            self.waiting = water.make(bc, self.cat, self.cat.cup(spec.held.variant), self.arm)
        self._look(perturbation)
        if self.renderer == "egl":          # its first two frames of a new scene still show some of the last one's
            for _ in range(EGL_WARM_FRAMES):
                self._render()
            self.frame = 0

    def _look(self, pert: perturb.Perturbation | None) -> None:
        """Apply a demo's perturbation to what the cameras see (the light, colours, visual-only objects, the
        cameras, the sensor); physics is left as it was. Every build starts from the catalogue's look."""
        self.perturbation, self.frame = pert, 0
        self.decor = []                                    # (visual shape, position, orientation): `_decor`
        self.light, self.matrices, self.views = self.cat.light.render_args(), dict(self.nominal), self.cat.cameras
        if pert is None:
            return
        bc = self.bc
        if (light := pert.get("light")) is not None:
            self.light = Light(**{k: light[k] for k in Light.__dataclass_fields__}).render_args()
        if pert.get("camera") is not None:
            self.views = pert.cameras(self.cat)
            self.matrices = {c: pybullet_matrices(self.views[c], self.width, self.height) for c in self.cameras}
        if (table := pert.get("table")) is not None:
            texture = table["texture"]
            args = {"rgbaColor": table["rgba"]} if texture is None else {
                "rgbaColor": [1, 1, 1, 1], "textureUniqueId": bc.loadTexture(self._pattern(table["rgba"], texture))}
            bc.changeVisualShape(self.table, -1, **args)
        if (objects := pert.get("objects")) is not None:
            for item in objects["recoloured"]:
                body = self.bodies[item["body"]]
                for k, shape in enumerate(bc.getVisualShapeData(body)):
                    if np.allclose(shape[7], item["from"], atol=1e-3):       # the object's own colour, not its contents
                        bc.changeVisualShape(body, shape[1], shapeIndex=k, rgbaColor=item["rgba"])
        if (extra := pert.get("distractors")) is not None:
            for d in extra["added"]:
                self._decor(d["shape"], d["size"], d["rgba"], d["xyz"], d["yaw"])
        if (bg := pert.get("background")) and "floor" in bg:
            self._decor("box", FLOOR[1], bg["floor"], FLOOR[0], 0.0)
            for xyz, size in WALLS:
                self._decor("box", size, bg["wall"], xyz, 0.0)

    def _decor(self, shape: str, size, rgba, xyz, yaw: float) -> None:
        """A visual-only thing standing at `xyz`, in the frames and never in physics: its body exists only while a
        frame is drawn (`_decor_shown`). A body without a collision shape still changes what Bullet's solver does
        with the water's contacts (a perturbed pour would drift from its clean twin); one made and removed does not."""
        if shape == "sphere":
            vis = self.bc.createVisualShape(p.GEOM_SPHERE, radius=size[0] / 2, rgbaColor=rgba)
        elif shape == "cylinder":
            vis = self.bc.createVisualShape(p.GEOM_CYLINDER, radius=size[0] / 2, length=size[2], rgbaColor=rgba)
        else:
            vis = self.bc.createVisualShape(p.GEOM_BOX, halfExtents=[s / 2 for s in size], rgbaColor=rgba)
        z = xyz[2] if shape != "sphere" else size[0] / 2
        self.decor.append((vis, (xyz[0], xyz[1], z), self.bc.getQuaternionFromEuler((0, 0, yaw))))

    @contextlib.contextmanager
    def _decor_shown(self):
        """The decor's bodies, for the frames drawn inside (none where there is no decor)."""
        bodies = [self.bc.createMultiBody(0, -1, vis, pos, orn) for vis, pos, orn in self.decor]
        try:
            yield
        finally:
            for b in bodies:
                self.bc.removeBody(b)

    def _pattern(self, rgba, texture: dict) -> str:
        """A two-colour checker of the drawn period, written once per process as a PNG the renderer loads."""
        import tempfile

        import matplotlib.image

        key = (tuple(np.round(rgba, 6)), tuple(np.round(texture["second"], 6)), texture["period"])
        if key not in self._textures:
            n, k = 256, texture["period"]
            cells = ((np.arange(n)[:, None] // k + np.arange(n)[None, :] // k) % 2).astype(bool)
            img = np.where(cells[..., None], np.asarray(texture["second"][:3]), np.asarray(rgba[:3]))
            if not self._texture_dir:                      # removed by close(), or at exit for a world never closed
                import shutil
                import weakref

                self._texture_dir = tempfile.mkdtemp(prefix="workbench-textures-")
                weakref.finalize(self, shutil.rmtree, self._texture_dir, ignore_errors=True)
            path = f"{self._texture_dir}/table_{len(self._textures)}.png"
            matplotlib.image.imsave(path, (np.clip(img, 0, 1) * 255).astype(np.uint8))
            self._textures[key] = path
        return self._textures[key]

    def _index_links(self) -> None:
        self.joint_index: dict[str, int] = {}
        self.link_index: dict[str, int] = {}
        for i in range(self.bc.getNumJoints(self.arm)):
            info = self.bc.getJointInfo(self.arm, i)
            self.joint_index[info[1].decode()] = i
            self.link_index[info[12].decode()] = i
        self.joints = [self.joint_index[n] for n in JOINT_NAMES]
        self.tcp = self.link_index[TCP_LINK]
        self.efforts = [j.effort for j in self.arm_spec.joints]

    def reset_joints(self, q: np.ndarray) -> None:
        for j, v in zip(self.joints, q):
            self.bc.resetJointState(self.arm, j, float(v))
        self.command(q)

    # --- acting ---------------------------------------------------------------------------------
    def command(self, q: np.ndarray) -> None:
        """Position control toward `q`, at the servos' rated effort."""
        self.bc.setJointMotorControlArray(self.arm, self.joints, p.POSITION_CONTROL,
                                          targetPositions=[float(v) for v in q], forces=self.efforts,
                                          positionGains=[0.3] * 6, velocityGains=[1.0] * 6)

    def step(self, n: int = 1) -> None:
        for _ in range(n):
            self.bc.stepSimulation()

    def attach(self, body: int) -> None:
        """Fix `body` to the tcp link where it is now (a held or grasped object)."""
        pos, orn = self.tcp_pose()
        bpos, born = self.bc.getBasePositionAndOrientation(body)
        inv_pos, inv_orn = self.bc.invertTransform(pos, orn)
        rel_pos, rel_orn = self.bc.multiplyTransforms(inv_pos, inv_orn, bpos, born)
        for name in GRIPPER_LINKS + ("wrist",):
            self.bc.setCollisionFilterPair(self.arm, body, self.link_index[name], -1, 0)
        self.held_constraint = self.bc.createConstraint(self.arm, self.tcp, body, -1, p.JOINT_FIXED, (0, 0, 0),
                                                        rel_pos, (0, 0, 0), rel_orn)
        self.bc.changeConstraint(self.held_constraint, maxForce=50)
        self.held_body = body

    def release(self) -> None:
        """Let go of what the gripper holds (an opened gripper): physics has it from here. Its collisions with the
        gripper stay off, so jaws that open round it do not knock it."""
        if self.held_constraint is not None:
            self.bc.removeConstraint(self.held_constraint)
        self.held_constraint = self.held_body = None

    def try_grasp(self, body: int) -> bool:
        """The expert's grasp rule: `body` is attached when both jaws touch it. Whether the gripper holds it now."""
        if self.held_body is None and self.jaws_touch(body):
            self.attach(body)
        return self.held_body == body

    def pour_water(self, cup_body: int, cup: CupSpec) -> None:
        """Fill `cup_body` with the catalogue's particles (once; water.py), unless they are switched off."""
        if not self.particles and self.cat.particles.mode == "particles":
            if self.waiting and len(self.waiting) == water.particle_count(self.cat, cup):
                water.pour_into(self.bc, self.cat, self.waiting, cup_body, cup)
                self.particles, self.waiting = self.waiting, []
            else:                                           # a cup the scene did not hold: made now
                self.particles = water.spawn(self.bc, self.cat, cup_body, cup, self.arm)

    def jaws_touch(self, body: int, tol: float = 0.002) -> bool:
        """Both jaws (the fixed one on `gripper`, the moving `jaw`) within `tol` of `body`."""
        return all(self.bc.getClosestPoints(self.arm, body, tol, linkIndexA=self.link_index[name])
                   for name in ("gripper", "jaw"))

    # --- observing ------------------------------------------------------------------------------
    def joint_positions(self) -> np.ndarray:
        return np.array([s[0] for s in self.bc.getJointStates(self.arm, self.joints)])

    def tcp_pose(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        s = self.bc.getLinkState(self.arm, self.tcp, computeForwardKinematics=True)
        return s[4], s[5]

    def object_poses(self) -> np.ndarray:
        """(n_objects, 7): xyz + xyzw quaternion of every object, in spec order then the held one."""
        out = [np.concatenate(self.bc.getBasePositionAndOrientation(b)) for b in self.bodies]
        return np.array(out).reshape(len(self.bodies), 7)

    def state(self) -> np.ndarray:
        """Joint positions then object poses: enough to restore the scene."""
        return np.concatenate([self.joint_positions(), self.object_poses().ravel()])

    def render(self) -> dict[str, np.ndarray]:
        """Every camera's frame by its dataset key: `obs/<camera>_image` RGB (H, W, 3) uint8 and, if asked for,
        `obs/<camera>_depth` (H, W, 1) float32, metres along the optical axis."""
        with self._decor_shown():
            return self._render()

    def _render(self) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {}
        for cam in self.cameras:
            view, proj = self.matrices[cam]
            with quiet_fds() if self._quiet_frames else contextlib.nullcontext():
                _, _, rgba, zbuf, _ = self.bc.getCameraImage(self.width, self.height, view, proj,
                                                             renderer=self._flag,
                                                             flags=p.ER_NO_SEGMENTATION_MASK, shadow=0, **self.light)
            # a view: the recorder's np.stack makes the one copy that is needed
            rgb = np.asarray(rgba, dtype=np.uint8).reshape(self.height, self.width, 4)[:, :, :3]
            pert = self.perturbation
            sensed = pert.get("sensor") if pert else None
            out[image_key(cam)] = rgb if pert is None or sensed is None else perturb.sensor(
                rgb, sensed, pert.seed, self.frame * len(self.cameras) + self.cameras.index(cam))
            if self.depth:
                z = np.asarray(zbuf, dtype=np.float64).reshape(self.height, self.width, 1)
                out[depth_key(cam)] = linear_depth(z, self.camera(cam))
        self.frame += 1
        return out

    def camera(self, name: str):
        """A camera as this demo renders it (moved, where the camera factor is on)."""
        return self.views[name]

    def close(self) -> None:
        if self._texture_dir:
            import shutil

            shutil.rmtree(self._texture_dir, ignore_errors=True)
        _disconnect(self.bc)


def _disconnect(bc) -> None:
    """Disconnect a client quietly (the EGL plug-in says goodbye on fd 1), once."""
    try:
        with quiet_fds():
            bc.disconnect()
    except p.error:
        pass
