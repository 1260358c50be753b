"""Assumption envelopes: each claim's own criterion evaluated across the declared ranges."""

from .analysis import (ALL_CRITERIA, EnvelopeAnalysis, analyse, assumption_point,
                       enveloped_claims, evaluate_criterion)
from .bisect import REL_TOL, bisect_batched, sig3
from .criteria import CRITERIA, Criterion, Point, batch_metrics, c1_sampled_radius

__all__ = ["ALL_CRITERIA", "CRITERIA", "REL_TOL", "Criterion", "EnvelopeAnalysis", "Point", "analyse",
           "assumption_point", "batch_metrics", "bisect_batched", "c1_sampled_radius",
           "enveloped_claims", "evaluate_criterion", "sig3"]
