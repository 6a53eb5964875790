"""`python -m planner.engine`: compile the engine's numba kernels into numba's on-disk cache (the Makefile
does it once after installing, so that no solve pays the compilation)."""
from .critical_tabu import warm_up
from .kernels import HAVE_NUMBA

print(f"engine kernels {'compiled and cached' if HAVE_NUMBA else 'in plain Python (numba not in use)'} "
      f"in {warm_up():.1f} s")
