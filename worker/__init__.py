"""HNE Lab worker side: the pure evolution engine (``worker.evolution``) and its adapters."""
