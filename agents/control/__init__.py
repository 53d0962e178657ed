"""Controllers behind the :class:`~agents.policy.Policy` contract.

* :class:`PredefinedTimeBackstepping` (``kind: predefined_time``, :mod:`.backstepping`,
  config :class:`BacksteppingConfig`): the paper's adaptive neural predefined-time design.
* :class:`ClassicalBackstepping` (``kind: classical``, :mod:`.classical`): the same design
  without the predefined-time terms (configs/controller/classical.yaml).
* :class:`CascadedPID` (``kind: pid``, :mod:`.pid`): three nested discrete PID loops
  (configs/controller/pid.yaml).
* :class:`DiscreteFeedbackLinearization` (``kind: oracle``, :mod:`.oracle`): exact-model
  feedback linearisation of the sampled plant (configs/controller/oracle.yaml).
* :class:`PrescribedTimeTracking` (``kind: prescribed_time``, :mod:`.prescribed_time`): the
  oracle's law on an error shaped to vanish by T_j, with a capped time-varying gain; T_j is
  its settling time (configs/controller/prescribed_time.yaml).

:func:`build_controller` builds any of them from a config mapping through the one table
:data:`CONTROLLER_KINDS`; :mod:`.rbf` holds the networks' Gaussian grid.

Left out: the Figure 3 comparator, the predefined-time fuzzy controller of Zhang, Chadli,
Xiang, "Predefined-Time Adaptive Fuzzy Control for a Class of Nonlinear Systems with Output
Hysteresis", IEEE TFS 31(8), 2522-2531, 2023 (ref. [45] of Zhang & Yu). Zhang & Yu do not
restate its law, and no public source of it was available to this project (a search of the
stored public pages and documentation found only the citation), so it cannot be implemented
faithfully; an invented approximation would misrepresent the comparison.

Every controller here reads only the raw observation (``obs[0:m]`` = x, ``obs[m:2m+1]`` =
y_r..y_r^(m), ``obs[2m+3]`` = held Q; never the time entry) and its own state, and steps N
closed loops together when ``predict`` gets an (N, obs_dim) batch (one row per closed loop;
``episode_start`` resets flagged rows). Units as in the environment: x1 rad, x2 rad/s,
x3 = I/M rad/s^2, u rad/s^3, t and dt in s.
"""

from agents.control.backstepping import PredefinedTimeBackstepping
from agents.control.backstepping_config import BacksteppingConfig
from agents.control.classical import ClassicalBackstepping, ClassicalConfig
from agents.control.kinds import CONTROLLER_KINDS, build_controller
from agents.control.oracle import DiscreteFeedbackLinearization, OracleConfig
from agents.control.pid import CascadedPID, LoopGains, PIDConfig
from agents.control.prescribed_time import PrescribedTimeConfig, PrescribedTimeTracking

__all__ = [
    # the paper's controller
    "PredefinedTimeBackstepping",
    "BacksteppingConfig",
    # baselines
    "ClassicalBackstepping",
    "ClassicalConfig",
    "CascadedPID",
    "PIDConfig",
    "LoopGains",
    "DiscreteFeedbackLinearization",
    "OracleConfig",
    "PrescribedTimeTracking",
    "PrescribedTimeConfig",
    # construction
    "CONTROLLER_KINDS",
    "build_controller",
]
