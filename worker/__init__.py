"""HNE Lab worker side: the pure evolution engine (``worker.evolution``) and its adapters.

Importing this package pins torch's CPU kernels (``worker.numerics``), so it must be imported
before torch is; every entry point (``hne``, the tests, the benchmarks) does that first.
"""

from worker.numerics import pin_cpu_kernels

pin_cpu_kernels()
