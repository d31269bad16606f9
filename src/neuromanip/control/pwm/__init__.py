"""Two-duty PWM control of the SMA hand with generalised networks (seed 002, section 5,
Figures 8–9), retuned online from what every move achieved.

The scheme of the seed
    Two duty ratios: a *move* duty that drives the joint (``move_duty``; 1 is Fig. 8's
    "maximum speed", less is Fig. 9's slower move) and a *hold* duty that keeps it. When the
    operator changes the reference, a generalised network says how long to switch the move
    voltage across the wire (for a move down: how long to switch it off); then the hold duty
    takes over. The network is retuned continuously, so it follows the ambient temperature.

What the controller measures and estimates (per actuator, at the 50 Hz control rate)
    * the joint angle (the camera of section 7; here the simulated angle),
    * a thermal observer z: the wire's temperature above ambient in units of "duty of a hot
      wire", from the duty it applied and datasheet constants — a first-order lag with the
      wire's time constant, the martensite's lower resistance (more power at the same
      voltage) and the latent heat taken or given while the angle changes:

          z ← z + (1 − e^{−Δt/τ}) (D / (1 − r ξ̂) − z) + κ Δξ̂,   ξ̂ = 1 − θ / θ_span

      (tests/test_pwm_controller.py checks it against the simulated wire to ~1 K).

Hysteresis, and why the hold duty is learned too
    The wire transforms on heating only above the heating edge and on cooling only below
    the cooling edge; between them (the hysteresis window, ~25 K wide) the angle holds. Both
    edges move with the ambient temperature (~1/164 duty per K) and depend on the angle and
    on the direction the joint arrived from. The controller learns the edges as functions
    of the angle (the *edge network*, 4 outputs per actuator: heating/cooling edge after an
    up/down arrival) from the value of z at which each move sets the joint in motion
    ("onset"), and from creep or droop while holding. The hold duty puts the wire at
    ``hold_fraction`` of the window at the reference angle (the middle by default), so a
    held joint neither creeps nor droops and the next move starts a known distance from its
    edge.

The onset scheme (``move_scheme="onset"``, the default)
    A move has three stages. 1: the move duty up (off down) until the observer's z is
    ``approach_margin`` short of the learned edge (the heating is planned by the observer,
    not timed by a network). 2: the *approach*, a duty whose steady z is
    ``approach_drive`` past that edge, until the joint is seen to move (the onset, at z
    less the onset lag, is the edge the move crossed: the edge network learns it). 3: the
    rest of the move, at the approach drive past the edge just measured, for as long as
    the timing network says from (the angle at the onset, the target, u = z − that edge).
    The ambient moves the edges, and only the edges: the rest is timed from where the wire
    actually started to transform, so a 10–15 C change costs ~1 deg on the first
    staircase, not 20. The first move from a cold wire is one more kind of move, learned
    the same way (``up_from_cold``). Only moves whose onset came in the approach train the
    timing network (one seen in stage 1 found the edge further off than the margin).

The onset lag (``observer.derived_onset_lag``)
    When the controller sees the onset, z has moved on since the true onset by the heat of
    the travel to the threshold (the A_s..A_f width plus the latent heat per degree) and by
    the observer's heating rate times ``config.onset_delay_s``: the joint's lag, the
    sensor's ``sensor_delay_s`` and the median filter's delay. A camera sets its delay in
    ``sensor_delay_s``; ``onset_lag`` = a number overrides the derivation.

The timed scheme (``move_scheme="timed"``, the first design)
    Inputs: the angle at the start, the target angle and u = z − (the edge the move has to
    cross): the distance to the edge, which makes the timing nearly independent of the
    ambient. Outputs: for each of seven kinds of move per actuator — up after an up
    arrival, up after a down arrival, down after up, down after down, up from a cold wire,
    and upward / downward corrections — the heat the pulse must deliver above the losses,
    in duty·s. The pulse length is that divided by the net drive at the edge (move duty
    over (1 − r ξ̂) minus the heating edge going up, the cooling edge going down: the loss
    there), so a warmer room that heats faster gives a shorter pulse without relearning
    (``normalise_by_drive``). After each move has settled (``settle_s``), the sample
    (start angle, *achieved* angle, u) → pulse × drive used is an exact example of the
    inverse model, and Eq. 10 (``eq10_update``) trains on it.

Corrections (optional, ``max_corrections``): after a further ``correction_delay_s``, a joint
off its reference by more than ``correction_tolerance_deg`` gets another, shorter move with
its own output of the network. The seed's scheme has none (the default); measured on the
Fig. 11 staircase they make matters worse (2–3 moves per step, 3–7 deg errors instead of
~1 deg): a correction leaves the wire in a state the next step's move has not learnt.
``replan_at_onset`` (off) asks the network again when the joint starts to move; at full
duty the joint's ~50 ms lag makes that too late for 10 deg steps (measured: worse).

Modules: ``config`` (``PWMConfig``, ``NOISY_SENSOR``, output indices; light),
``observer`` (the thermal observer), ``networks`` (the two networks and their prior),
``learning`` (Eq. 10 / SGD retuning), ``controller`` (``PWMController``), ``loop``
(``run_control``, ``staircase``, the results); the MLP baseline is ``nets.tanh_mlp``.
"""

import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach(
    __name__,
    submod_attrs={
        "config": [
            "COLD",
            "COOL_DOWN",
            "COOL_UP",
            "CD",
            "CU",
            "DD",
            "DEG",
            "DU",
            "EDGE_KINDS",
            "HEAT_DOWN",
            "HEAT_UP",
            "MOVE_KINDS",
            "N_EDGES",
            "N_KINDS",
            "NOISY_SENSOR",
            "UD",
            "MoveScheme",
            "onset_delay_s",
            "UU",
            "FloatArray",
            "NetworkKind",
            "PWMConfig",
        ],
        "controller": ["PWMController"],
        "learning": ["train_columns"],
        "loop": [
            "Controller",
            "ControlTrace",
            "MeasureFn",
            "Segment",
            "SegmentResult",
            "run_control",
            "staircase",
        ],
        "networks": [
            "MLPNetwork",
            "build_networks",
            "fit_prior",
            "multilayer_timing",
            "onset_seconds_per_rad",
            "parameter_count",
            "prior_edges",
            "prior_timing",
            "prior_timing_onset",
        ],
        "observer": [
            "derived_onset_lag",
            "heating_rate",
            "observer_constants",
            "observer_update",
        ],
    },
)
