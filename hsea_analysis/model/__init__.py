"""The actuator model shared by simulation and analyses: parameter layout, hydraulics, reference, plant.

Submodules (imported explicitly, so that ``import hsea_analysis.model.layout`` stays light):

* :mod:`~hsea_analysis.model.layout` -- the packed parameter vector ``P`` and the controller state;
* :mod:`~hsea_analysis.model.hydraulics` -- alpha, beta, phi of eq. (2) and ``K_es`` (29), compiled;
* :mod:`~hsea_analysis.model.reference` -- ``F_r(t)`` of Fig. 3 (numpy and compiled);
* :mod:`~hsea_analysis.model.plant` -- the compiled plant (8), d1 (39) and the measured ``F_e``;
* :mod:`~hsea_analysis.model.equilibrium` -- the rest point holding a constant force.
"""

__all__: list[str] = []
