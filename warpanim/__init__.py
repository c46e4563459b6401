"""warpanim: physics-based character animation at crowd scale, on the GPU through NVIDIA Warp.

    import warpanim as wa
    ch = wa.load_character("humanoid")
    tau = wa.dynamics.inverse_dynamics(ch, q, qd, qdd)

See README.md and DESIGN.md for the conventions (MuJoCo's qpos/qvel layout, SI units, Z-up).
"""

from . import _warp  # noqa: F401  (quiet Warp before anything compiles)
from . import dynamics
from .character import Character, CharacterError, load_character
from .simulation import ContactParams, Simulation

__all__ = ["Character", "CharacterError", "ContactParams", "Simulation", "dynamics", "load_character"]
__version__ = "0.1.0"
