"""Parameter declarations of the adaptive_controller node (defaults from wdm_core.control.PARAM_DEFAULTS)."""
from rclpy.parameter import Parameter

from wdm_core.adaptation import PARAM_DOCS as ADAPTATION_DOCS
from wdm_core.control import BETA_LIMIT, INERTIA_RATIO_RANGE
from wdm_core.control import PARAM_DEFAULTS as D
from wdm_core.servo_comp import PARAM_DOCS as SERVO_COMP_DOCS
from wdm_ros.params import ParamSpec

#: The per-basis-function parameters (one value per entry of ``basis``): declared typed and unset, so that
#: unset they take wdm_core.control.per_basis_defaults for the chosen basis.
_PER_BASIS = Parameter.Type.DOUBLE_ARRAY

SPECS = [
    ParamSpec('trigger', D['trigger'], "'timer': 61.03 Hz timer using the newest encoder sample (real time); "
              "'sample': one step per received encoder sample at its stamp (lockstep, use_sim_time true)"),
    ParamSpec('timing_mode', D['timing_mode'], "Timer trigger only: 'executor' = an rclpy timer on the executor; "
              "'thread' = a dedicated thread sleeping to absolute deadlines that steps and publishes "
              "(as ros2_control's controller manager; docs/benchmarks.md compares both)"),
    ParamSpec('thread_priority', D['thread_priority'], "timing_mode 'thread': SCHED_FIFO priority of the control "
              "thread, 1..99 (0 = normal scheduling; needs CAP_SYS_NICE or an rtprio limit, "
              "else the start-up log says so)", 0, 99),
    ParamSpec('rate_hz', D['rate_hz'], 'Control rate, Hz (the paper: 61.03); also the period T of the '
              'estimator and the Euler updates', 1.0, 2000.0),
    ParamSpec('known_terms', D['known_terms'], "Known-terms parameter file (name in wdm_core/data or a path); "
              "'table2' = the paper's Table 2"),
    ParamSpec('trajectory', D['trajectory'], "Maneuver preset: 'baseline', 'high_rate', 'large_high_rate'"),
    ParamSpec('kp', D['kp'], 'Proportional gain of the error dynamics, 1/s^2 (times J_bar in pd_form '
              'inertia_scaled; N*m/rad in literal)', 0.0, 1e5),
    ParamSpec('kd', D['kd'], 'Derivative gain, 1/s (inertia_scaled) or N*m*s/rad (literal)', 0.0, 1e4),
    ParamSpec('ke', D['ke'], 'Error filter parameter of e1 = e_dot + ke e, 1/s (SPR needs kd >= ke)', 0.0, 1e4),
    ParamSpec('g1', D['g1'], 'Adaptation gain of beta (0 = no beta adaptation)', 0.0, 1e3),
    ParamSpec('g2', D['g2'], 'Adaptation gain of the inertia ratio (0 = inertia known)', 0.0, 1e3),
    ParamSpec('deadband_deg', D['deadband_deg'], 'No update while |e| is below this, deg', 0.0, 45.0),
    ParamSpec('cutoff_hz', D['cutoff_hz'], 'Estimator filter cutoff omega_c, Hz', 0.01, 1000.0),
    ParamSpec('j_nom', D['j_nom'], 'Nominal inertia J_nom, kg*m^2 (0 = from known_terms)', 0.0, 100.0),
    ParamSpec('pd_form', D['pd_form'], "'inertia_scaled': xi = J_bar (theta_d_ddot + kd e_dot + kp e) - ... "
              "(Eq. 3); 'literal': xi = J_bar theta_d_ddot + kp e + kd e_dot - ... (as printed)"),
    ParamSpec('adaptation_units', D['adaptation_units'], "Units of e1 in the update laws: 'rad' or 'deg'"),
    ParamSpec('update_sign', D['update_sign'], "'lyapunov' (stable for e = theta_d - theta) or 'paper' "
              "(the printed signs; diverges, kept for comparison)"),
    ParamSpec('saturation_policy', D['saturation_policy'], "'skip': no update on a step whose phi was clipped; "
              "'update': update anyway"),
    ParamSpec('inertia_regressor', D['inertia_regressor'], "Regressor of the inertia-ratio update: 'measured' "
              "(theta_ddot estimate, the paper) or 'desired' (theta_d_ddot)"),
    ParamSpec('phi_min_deg', D['phi_min_deg'], 'Lower servo travel limit for the command, deg', -90.0, 90.0),
    ParamSpec('phi_max_deg', D['phi_max_deg'], 'Upper servo travel limit for the command, deg', -90.0, 90.0),
    ParamSpec('adapt', D['adapt'], 'Adaptation enabled at start (service ~/set_adaptation toggles it)',
              read_only=False),
    ParamSpec('basis', D['basis'], 'Basis functions F of the unknown moment beta . F, by name from the table '
              "BASIS_FUNCTIONS in wdm_core/basis.py; default the paper's four"),
    ParamSpec('beta_initial', _PER_BASIS, 'Initial beta estimates (cold start), one per basis function, in N*m '
              f'per unit of F_i, within +-{BETA_LIMIT:g}; unset = 0 each (was beta0)'),
    ParamSpec('gain_weights', _PER_BASIS, 'Multipliers of g1, one per basis function (> 0); unset = 1 each'),
    ParamSpec('inertia_ratio0', D['inertia_ratio0'], 'Initial inertia ratio Lambda = J_bar/J_nom',
              *INERTIA_RATIO_RANGE),
    ParamSpec('projection', D['projection'], 'Parameter projection (beyond the paper): clip Lambda and beta'),
    ParamSpec('inertia_ratio_min', D['inertia_ratio_min'], 'Projection: lower bound of Lambda', 1e-3, 100.0),
    ParamSpec('inertia_ratio_max', D['inertia_ratio_max'], 'Projection: upper bound of Lambda', 1e-3, 100.0),
    ParamSpec('beta_bound', D['beta_bound'], 'Projection: |beta_i| bound, N*m', 1e-6, BETA_LIMIT),
    ParamSpec('estimates_file', D['estimates_file'], 'Warm start: load estimates from this YAML at start (values '
              'outside the ranges of beta_initial/inertia_ratio0, or for another basis, refuse start-up; a '
              'missing or unreadable file is a '
              'warning and a cold start); default path of ~/save_estimates'),
    ParamSpec('estimates_file_required', D['estimates_file_required'], 'A missing or unreadable estimates_file '
              'refuses start-up (exit 2) instead of a cold start'),
    ParamSpec('safe_phi_deg', D['safe_phi_deg'], 'Wing command held while no encoder sample is fresh, a sample '
              'is rejected or the source reports a fault, deg; inside [phi_min_deg, phi_max_deg]', -90.0, 90.0),
    ParamSpec('stale_periods', D['stale_periods'], 'A sample older than this many periods is stale '
              '(timer trigger): hold safe_phi_deg', 0.5, 1000.0),
    ParamSpec('ready_wait_for', D['ready_wait_for'], "trigger 'sample' (lockstep): comma-separated node names "
              '(e.g. plant_sim,wdm_bag_recorder) whose /wdm/ready announcement the first step '
              'waits for, every output topic matched in both directions (wdm_ros.readiness); empty = at once'),
    # input guard and fault/resume protocol (wdm_core/input_guard.py, wdm_core/resume.py)
    ParamSpec('theta_min_deg', D['theta_min_deg'], 'Plausible pitch range, lower end: a sample below is rejected, '
              'deg', -360.0, 360.0),
    ParamSpec('theta_max_deg', D['theta_max_deg'], 'Plausible pitch range, upper end, deg', -360.0, 360.0),
    ParamSpec('max_theta_rate_deg_s', D['max_theta_rate_deg_s'], 'A sample moving faster than this from the '
              'previous one is rejected as a jump, deg/s', 1.0, 1e6),
    ParamSpec('max_future_s', D['max_future_s'], 'Trigger timer: a sample stamped further ahead of the '
              "controller's clock is rejected (future stamp or clock stepped back), s", 0.0, 10.0),
    ParamSpec('resume_samples', D['resume_samples'], 'After a safe hold: consecutive good samples (which restart '
              'the estimator) before control resumes', 5, 100000),
    ParamSpec('resume_ramp_s', D['resume_ramp_s'], 'On resume: the reference blends from the held angle onto the '
              'running maneuver over this time, adaptation frozen, s', 0.0, 60.0),
    ParamSpec('fault_rollback_s', D['fault_rollback_s'], 'On a fault the estimates return to their value this '
              'long before the hold began (undoes adaptation on samples a fault detector flagged late), s', 0.0, 60.0),
    ParamSpec('brief_gap_s', D['brief_gap_s'], 'A hold with only stale samples (no rejected or fault-marked one) '
              'up to this long is a gap: control carries on at the next fresh sample, no rollback or ramp, s',
              0.0, 60.0),
]
# the adaptation laws beyond the paper's (wdm_core.adaptation, docs/controller.md)
SPECS += [ParamSpec(name, _PER_BASIS if D[name] is None else D[name], text, lo, hi)
          for name, (text, lo, hi) in {**ADAPTATION_DOCS, **SERVO_COMP_DOCS}.items()]
