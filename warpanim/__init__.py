"""warpanim: physics-based character animation at crowd scale, on the GPU through NVIDIA Warp.

    import warpanim as wa
    ch = wa.load_character("humanoid")
    tau = wa.dynamics.inverse_dynamics(ch, q, qd, qdd)

See README.md and DESIGN.md for the conventions (MuJoCo's qpos/qvel layout, SI units, Z-up).
"""

from . import _warp  # noqa: F401  (quiet Warp before anything compiles)
from . import dynamics
from .character import Character, CharacterError, load_character
from .compound import CompoundMovement, Part, StartEnd, StartStart
from .conditions import All, Any, Condition, ConditionError, Coordinate, Elapsed, Not, Support
from .movement import ElementaryMovement, MovementError, MovementState
from .movement_file import load_movement
from .params import Param, ParamError
from .scheduler import Scheduler
from .simulation import ContactParams, Simulation

__all__ = ["All", "Any", "Character", "CharacterError", "CompoundMovement", "Condition", "ConditionError",
           "ContactParams", "Coordinate", "Elapsed", "ElementaryMovement", "MovementError", "MovementState", "Not",
           "Param", "ParamError", "Part", "Scheduler", "Simulation", "StartEnd", "StartStart", "Support",
           "dynamics", "load_character", "load_movement"]
__version__ = "0.1.0"
