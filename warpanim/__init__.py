"""warpanim: physics-based character animation at crowd scale, on the GPU through NVIDIA Warp.

    import warpanim as wa
    ch = wa.load_character("humanoid")
    tau = wa.dynamics.inverse_dynamics(ch, q, qd, qdd)

See README.md and DESIGN.md for the conventions (MuJoCo's qpos/qvel layout, SI units, Z-up).
"""

import os as _os

# Imported from a source checkout (the repository root on sys.path, as for `python -m` or a Ray
# worker started there), kernels/, motions/ and scenes/ beside this folder are the subpackages
# warpanim.kernels, .motions and .scenes, as they are once installed.
_root = _os.path.dirname(_os.path.dirname(_os.path.abspath(__file__)))
if not _os.path.isdir(_os.path.join(__path__[0], "kernels")) and _os.path.isfile(
        _os.path.join(_root, "kernels", "__init__.py")):
    __path__.append(_root)

from . import _warp  # noqa: E402, F401  (quiet Warp before anything compiles)
from . import dynamics, ik
from .character import Character, CharacterError, load_character
from .compound import CompoundMovement, Part, StartEnd, StartStart
from .conditions import All, Any, Condition, ConditionError, Coordinate, Elapsed, Not, Support
from .movement import ElementaryMovement, MovementError, MovementState, PackedKeys
from .movement_file import load_movement
from .params import Param, ParamError
from .bvh import BVHError, read_bvh
from .result import Result
from .retarget import load_map, retarget
from .run import run
from .scene import Scene, SceneError, load_scene
from .scheduler import Scheduler
from .simulation import ContactParams, Simulation
from .sweep import sweep
from .sweep_spec import SweepError, SweepSpec, parse_sweep


def export_bvh(result, path, instance: int = 0):
    """Write one instance of a result as BVH (warpanim/export_bvh.py)."""
    from .bvh import export_bvh as export
    return export(result, path, instance)


def export_usd(results, path, contact=None):
    """Write results as a UsdSkel stage (warpanim/export_usd.py); usd-core is imported on use."""
    from .usd import export_usd as export
    return export(results, path, contact)


__all__ = ["All", "Any", "BVHError", "Character", "CharacterError", "CompoundMovement", "Condition", "ConditionError",
           "ContactParams", "Coordinate", "Elapsed", "ElementaryMovement", "MovementError", "MovementState", "Not", "PackedKeys",
           "Param", "ParamError", "Part", "Result", "Scene", "SceneError", "Scheduler", "Simulation", "StartEnd", "StartStart", "Support", "SweepError", "SweepSpec",
           "dynamics", "export_bvh", "ik", "export_usd", "load_character", "load_map", "load_movement", "load_scene", "parse_sweep", "read_bvh", "retarget", "run", "sweep"]
__version__ = "0.1.0"
