"""The hybrid localizer: a particle filter whose proposal includes the sequence matcher's lines."""

from localizers.hybrid.config import HybridConfig, hybrid_filter
from localizers.hybrid.localizer import HybridLocalizer

__all__ = ["HybridConfig", "HybridLocalizer", "hybrid_filter"]
