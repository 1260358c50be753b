"""Control laws of the paper, one module per law, all with the call shape ``law(t, x, c, r, fe, P, cdot)``.

* ``drc`` -- C1, backstepping DRC (9)-(13) inside the impedance loop (27);
* ``pid_impedance`` -- C2, position PID (37) on ``x_c = x_r + x_p``;
* ``force_pid`` -- C3, direct force PID (38);
* ``pid_position`` -- C4, position PID on ``x_r`` without the impedance model;
* ``impedance`` -- the impedance filter (26)/(35); ``adaptive`` -- the estimator (22) and ``x_r`` (28).

The laws are compiled with numba and take the packed parameter vector of
:func:`hsea_analysis.model.layout.pack`.
"""

__all__ = ["CONTROLLERS", "CONTROLLER_MODULES"]

#: the registry, the one declaration: controller name -> its module here (each has ``law``).  The
#: compiled loop numbers them 1, 2, ... in this order (``sim.kernel.control`` dispatches on the
#: number; tests/test_controllers.py checks that it calls each module's law).
CONTROLLER_MODULES = {"C1": "drc", "C2": "pid_impedance", "C3": "force_pid", "C4": "pid_position"}
CONTROLLERS = tuple(CONTROLLER_MODULES)
