"""Localizers for LGPR: they work on arrays of scans and odometry only.

This package never imports :mod:`lgpr_sim` or :mod:`envs`.
"""

from localizers.base import Estimate, Localizer
from localizers.descriptors.catalog import (
    Descriptor,
    available_descriptors,
    get_descriptor,
    register_descriptor,
)
from localizers.hybrid import HybridConfig, HybridLocalizer, hybrid_filter
from localizers.particle_filter.filter import ParticleFilterConfig, ParticleFilterLocalizer
from localizers.sequence.localizer import SequenceLocalizer
from localizers.sequence.matching import SequenceMatchConfig, SequenceMatches, match_sequences
from localizers.sequence.rerank import MotionReranker, RerankConfig
from localizers.sequence.seqslam import SeqSLAMConfig, SeqSLAMLocalizer
from localizers.sequence.similarity import ncc_against, ncc_matrix, standardise

__all__ = [
    "Descriptor",
    "Estimate",
    "HybridConfig",
    "HybridLocalizer",
    "Localizer",
    "MotionReranker",
    "ParticleFilterConfig",
    "ParticleFilterLocalizer",
    "RerankConfig",
    "SeqSLAMConfig",
    "SeqSLAMLocalizer",
    "SequenceLocalizer",
    "SequenceMatchConfig",
    "SequenceMatches",
    "available_descriptors",
    "get_descriptor",
    "hybrid_filter",
    "match_sequences",
    "ncc_against",
    "ncc_matrix",
    "register_descriptor",
    "standardise",
]
