"""Controllers for the SMA hand: the two-duty PWM controller with generalised networks
(seed 002, section 5), PID and MLP baselines, and SVD complexity reduction (section 6)."""

from neuromanip.control.baselines import PIDConfig as PIDConfig
from neuromanip.control.baselines import PIDController as PIDController
from neuromanip.control.baselines import mlp_controller as mlp_controller
from neuromanip.control.pwm import ControlTrace as ControlTrace
from neuromanip.control.pwm import MeasureFn as MeasureFn
from neuromanip.control.pwm import PWMConfig as PWMConfig
from neuromanip.control.pwm import PWMController as PWMController
from neuromanip.control.pwm import Segment as Segment
from neuromanip.control.pwm import SegmentResult as SegmentResult
from neuromanip.control.pwm import observer_constants as observer_constants
from neuromanip.control.pwm import run_control as run_control
from neuromanip.control.pwm import staircase as staircase
from neuromanip.control.svd_reduction import LayerReduction as LayerReduction
from neuromanip.control.svd_reduction import NetworkReduction as NetworkReduction
from neuromanip.control.svd_reduction import ReducedLayer as ReducedLayer
from neuromanip.control.svd_reduction import ReducedNetwork as ReducedNetwork
from neuromanip.control.svd_reduction import layer_complexity as layer_complexity
from neuromanip.control.svd_reduction import network_complexity as network_complexity
from neuromanip.control.svd_reduction import reduce_layer as reduce_layer
from neuromanip.control.svd_reduction import reduce_network as reduce_network
