"""Mark a helper that block functions call, so it works both compiled and plain.

numba compiles the block functions it is handed, but not the plain Python
helpers they call; ``jitable`` registers such a helper with numba and returns
it unchanged, so interpreted runs call the very same function.
"""
from numba.extending import register_jitable as jitable

__all__ = ["jitable"]
