"""hsea_analysis: first-principles verification of HSEA force-tracking impedance control."""

from importlib.metadata import PackageNotFoundError, version

from .params import ParameterError, Params, load_params, paper_params

__all__ = ["ParameterError", "Params", "load_params", "paper_params", "__version__"]

try:
    __version__ = version("hsea_analysis")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0+unknown"
