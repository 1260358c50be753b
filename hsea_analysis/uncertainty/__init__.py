"""Uncertainty study: how likely each claim holds over declared parameter distributions (issue 15).

Modules: :mod:`.design` (scrambled Sobol' samples by global index, Saltelli rows),
:mod:`.claims` (the criteria judged and their continuous quantities), :mod:`.reduce`
(probabilities with Wilson intervals, Sobol' indices by SALib), :mod:`.executors` (in process,
local pool, Dask), :mod:`.study` (chunks, cache, the report's stage), :mod:`.command` (the
``hsea-report uncertainty`` command).
"""

from .claims import STUDY_CLAIMS, StudyClaim, study_claims
from .design import design_rows, row_params, rows_per_sample, unit_points
from .executors import EXECUTORS, run_chunks
from .reduce import Reducer, sobol_indices, wilson
from .study import (
    REPORT_CLAIMS,
    REPORT_SAMPLES,
    REPORT_SEED,
    ChunkResult,
    ChunkStore,
    Spec,
    StudyResult,
    analyse,
    chunks_of,
    evaluate_chunk,
    run_study,
)

__all__ = ["EXECUTORS", "REPORT_CLAIMS", "REPORT_SAMPLES", "REPORT_SEED", "STUDY_CLAIMS",
           "ChunkResult", "ChunkStore", "Reducer", "Spec", "StudyClaim", "StudyResult",
           "analyse", "chunks_of", "design_rows", "evaluate_chunk", "row_params",
           "rows_per_sample", "run_chunks", "run_study", "sobol_indices", "study_claims",
           "unit_points", "wilson"]
