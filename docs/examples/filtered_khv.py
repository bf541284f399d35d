"""A controller variant: the KHV controller behind a first-order filter on the measured y.

    y_f = 1/(tau_y s + 1) y,   then the KHV PT-ES controller of ScalarKHV on y_f

The parameter class extends ScalarKHV by one field with the controller's FMU role, so the FMU
has PTESController's parameters plus tau_y; fmu_values names the derived values (T, 2T,
1/Gamma0, ...) that a C FMU computes from them, the translated systems.params.derived function.
"""
from dataclasses import dataclass

import control

from blocks import Diagram
from blocks.lti_system import LTISystem
from fmu_build.runtime.models import Values
from systems.algorithms.khv_scalar import khv_controller
from systems.params import derived
from systems.params.declare import param
from systems.params.scalar import ScalarKHV
from systems.params.validate import positive
from systems.plants.dynamics import steady_state

Y0 = -14.6        # the paper's map at theta0 = -5: where the measured y starts


@dataclass
class FilteredKHV(ScalarKHV):
    tau_y: float = param(0.01, unit="s", fmu="controller", bounds="> 0",
                         doc="time constant of the filter on the measured y")
    fmu_values = Values(derived.khv_scalar_values, derived.KHV_SCALAR_VALUES)

    def __post_init__(self):
        super().__post_init__()
        self.tau_y = positive("tau_y", self.tau_y)


def filtered_khv(p: FilteredKHV) -> Diagram:
    """y -> filter -> KHV controller; the outputs of PTESController."""
    d = Diagram("filtered_khv")
    lag = control.tf([1.0], [p.tau_y, 1.0])
    d.add("filter", LTISystem(lag, x0=steady_state(LTISystem(lag), Y0)))      # at rest at y(0)
    d.add("khv", khv_controller(p))
    d.connect("filter.y", "khv.y")
    d.expose_input("y", "filter.u", unit="1", description="measured map output y(t)")
    for name in ("theta", "theta_hat", "z", "Gamma", "H_hat"):
        d.expose_output(name, f"khv.{name}", unit="1/s" if name == "z" else "1")
    return d
