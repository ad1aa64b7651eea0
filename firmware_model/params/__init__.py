"""Parameters: the PX4-named definition table and the store that holds, checks and persists values."""

from .store import Listener, ParamStore
from .table import BY_NAME, PARAMS, PRESETS, ParamDef, ParamType, to_float32

__all__ = [
    "BY_NAME",
    "PARAMS",
    "PRESETS",
    "Listener",
    "ParamDef",
    "ParamStore",
    "ParamType",
    "to_float32",
]
