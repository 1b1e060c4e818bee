"""Where the checkout's own inputs live: the configs and POV-Ray's hand-written styles.

Runs never write here.  Standard library only.
"""

from pathlib import Path

__all__ = ["REPO_ROOT", "CONFIG_DIR", "SCENES_DIR"]

REPO_ROOT = Path(__file__).resolve().parent.parent.parent
CONFIG_DIR = REPO_ROOT / "configs"
SCENES_DIR = REPO_ROOT / "scenes"
