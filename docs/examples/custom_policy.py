"""A custom policy: tilt each pulse away from healthy tissue along the field's gradient.

A policy is any class with ``name``, ``reset(seed)`` and ``act(view) -> PulseCommand``
(:mod:`lasersim.policy`). The view is read-only: the current surface, the signed target
field, the next centre, the beam, the planner's box and the pulse budget. The same class
runs under the Python API (below), the gym env, and the command line::

    PYTHONPATH=docs/examples lasersim episode --policy custom_policy:TiltFromHealthy --compare perpendicular --out runs/mine
    PYTHONPATH=docs/examples lasersim evaluate --policy custom_policy:TiltFromHealthy --policy planner
"""

import numpy as np

from lasersim.envs import LaserAblationEnv, LaserSurgery, episode_metrics, run_episode
from lasersim.policy import PulseCommand

CONFIG = None  # the default episode: 36 pulses along a sloped margin


class TiltFromHealthy:
    """Tilt by ``gain`` rad per mm/mm of the field's horizontal gradient at the centre, inside the box."""

    name = "tilt_from_healthy"

    def __init__(self, gain: float = 0.6) -> None:
        self.gain = gain

    def reset(self, seed=None) -> None:
        """Deterministic: nothing to seed."""

    def act(self, view) -> PulseCommand:
        center = view.next_center
        below = center - [0.0, 0.0, view.beam.amplitude]  # one nominal cut depth down
        step = 1e-4
        points = below + np.array([[step, 0, 0], [-step, 0, 0], [0, step, 0], [0, -step, 0]])
        phi = view.field.value(points)
        gradient = np.array([phi[0] - phi[1], phi[2] - phi[3]]) / (2 * step)
        # v = Rx(tx) Ry(ty) (0, 0, -1): +ty tips the beam towards -x, +tx towards +y; lean towards the target.
        theta = np.array([-self.gain * gradient[1], -self.gain * gradient[0], 0.0])
        return PulseCommand(np.clip(theta, view.theta_lower, view.theta_upper))


if __name__ == "__main__":
    surgery = LaserSurgery(CONFIG, arm="kinematic")
    for policy in (TiltFromHealthy(), "perpendicular"):
        result = run_episode(surgery, policy, seed=0)
        metrics = episode_metrics(result, surgery.config, surgery.tissue.cell_area)
        print(f"{metrics['policy']:>18}: removed target {metrics['removed_target_mm3']:.3f} mm^3, "
              f"over-cut {metrics['overcut_mm3']:.4f} mm^3, median tilt {metrics['tilt_deg_median']:.1f} deg")
    surgery.close()

    env = LaserAblationEnv(CONFIG, arm="kinematic")
    policy = TiltFromHealthy()
    env.reset(seed=0)
    policy.reset(seed=0)
    total, done = 0.0, False
    while not done:
        _, reward, terminated, truncated, info = env.step(policy.act(env.view))
        total, done = total + reward, terminated or truncated
    print(f"gym env return {total:.3f} mm^3 over {info['pulse_index'] + 1} pulses")
    env.close()
