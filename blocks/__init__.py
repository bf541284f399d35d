"""Block library for KHV prescribed-time Newton extremum seeking."""
from .base import Block
from .constant import Constant
from .diagram import Diagram, DiagramError
from .engine.simulator import Simulator
from .result import Result
from .gain import Gain
from .integrator import Integrator
from .oscillator import Oscillator
from .product import Product
from .pulse_gain import PulseGain
from .pulse_gain_rate import PulseGainRate
from .recorder import Recorder
from .sum_block import Sum
from .time_source import Time
from .transport_delay import TransportDelay

__all__ = [
    "Block", "Constant", "Diagram", "DiagramError", "Gain", "Integrator", "Oscillator",
    "Product", "PulseGain", "PulseGainRate", "Recorder", "Result", "Simulator", "Sum",
    "Time", "TransportDelay",
]

from .delayed_map import DelayedMap
from .dither import Dither
from .gamma_filter import GammaFilter
from .hessian_filter import HessianFilter
from .lti_system import LTISystem
from .static_map import StaticMap
from .z_filter import ZFilter

__all__ += ["DelayedMap", "Dither", "GammaFilter", "HessianFilter", "LTISystem", "StaticMap",
            "ZFilter"]
