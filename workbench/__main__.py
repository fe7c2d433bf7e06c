"""`python -m workbench` (and `torchrun -m workbench train ...`): the same CLI as the `workbench` command."""
from workbench.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
