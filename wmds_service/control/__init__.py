"""The control chain: motion cueing (MCA) -> motion control (MC) -> closed loop (setups)."""

from pathlib import Path

from plant._jit import register_kernel_sources

# this layer's kernels call the plant's: their compiled cache is keyed by both sources
register_kernel_sources(Path(__file__).parent)
