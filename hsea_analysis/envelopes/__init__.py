"""Assumption envelopes: each claim's own criterion evaluated across the declared ranges."""

from .analysis import EnvelopeAnalysis, analyse, assumption_point, evaluate_criterion
from .bisect import REL_TOL, bisect_batched, sig3
from .criteria import CRITERIA, Criterion, Point, batch_metrics, c1_sampled_radius

__all__ = ["CRITERIA", "REL_TOL", "Criterion", "EnvelopeAnalysis", "Point", "analyse",
           "assumption_point", "batch_metrics", "bisect_batched", "c1_sampled_radius",
           "evaluate_criterion", "sig3"]
