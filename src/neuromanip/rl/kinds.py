"""The checkpoint kinds ``rl.policy.load_policy`` turns into policies (light: no imports)."""

REACH_POLICY_KIND = "reach-policy"
"""One reaching network with its arm (``rl.policy.save_policy``)."""
GRASP_POLICY_KIND = "grasp-policy"
"""A hardness network and an RPN (``rl.grasp_policy.save_grasp_policy``)."""
SMA_CONTROLLER_KIND = "sma-pwm-controller"
"""The SMA study's PWM controller networks (``studies.sma.bench.CHECKPOINT_KIND``)."""
POLICY_KINDS = (REACH_POLICY_KIND, GRASP_POLICY_KIND, SMA_CONTROLLER_KIND)
