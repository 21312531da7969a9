"""Why does a ``resect`` episode stop where it does? A pass-by-pass record of one train episode.

    python docs/resect_diagnosis.py SETTINGS_JSON LESION [LESION ...]   # e.g. '{}' train_1 train_5
    python docs/resect_diagnosis.py --randomised '{}' train_7       # the env's domain randomisation on
    python docs/resect_diagnosis.py --sigma-scale 0.5 '{}' train_7  # the crater's width scaled, planner and tissue alike

For each lesion (train split, seed 0, ``arm="none"``, nominal or randomised) it runs ``resect`` with the
ResectSettings of SETTINGS_JSON and prints, per pass (plan / clean-up / budget): the pulses fired,
the over-cut they added (observed, below the boundary floor, mm^3), the residual above the floor
when it ended and why it ended (the stall rule, :meth:`ResectionPlanner.stalled`, with the pointing
error it saw; the plan empty: no planned amplitude left or every remaining site unsafe; the clean-up
or budget pass finding nothing; the stop rule). At the end: where the residual is (by distance to the
footprint's edge and by target thickness), and, counterfactual, how many pulses a fresh plan (from
zero, every lattice centre allowed again) would still find safe on the final surface. It only reads
the planner's state: the episode is the same pulse for pulse.

It writes no file. Bad arguments (SETTINGS_JSON not a JSON object of ResectSettings fields, an unknown
lesion, a scale that is not a number in (0, :data:`MAX_SIGMA_SCALE`], the old interface's environment
variables ``RANDOMISED`` or ``SIGMA_SCALE`` set) end in one line on stderr and exit code 2, before any episode.
"""

import argparse
import os
import sys

import numpy as np
from scipy.ndimage import distance_transform_edt

from lasersim.cli import run_guarded
from lasersim.errors import ConfigError, ParameterError
from lasersim.json_file import parse_json
from lasersim.planners.resection_planner import ResectSettings
from lasersim.planners.safe_amplitude import safe_amplitude
from lasersim.validation import as_positive

MAX_SIGMA_SCALE = 10.0
"""The widest crater the diagnosis scales to (times the fitted sigma)."""


def _phase(planner) -> str:
    if getattr(planner, "budget_pass", None) is not None:
        return "budget"
    return "clean-up" if getattr(planner, "cleanup", None) is not None else "plan"


def _record_stall_rule(planner, log: dict) -> None:
    """Make ``planner`` keep each verdict of its stall rule, with the pointing error it saw, in ``log["stall"]``."""
    rule = planner.stalled

    def stalled() -> bool:
        log["stall"] = (rule(), planner.pointing_error())
        return log["stall"][0]

    planner.stalled = stalled


def _why_ended(planner, phase: str, stall: tuple[bool, float] | None) -> str:
    """Why pass ``phase`` ended in the call whose stall-rule verdict was ``stall`` (None: not evaluated)."""
    if stall is None:  # next_pulse returned before the stall rule: the stop rule
        return "residual down to stop_residual"
    if stall[0]:
        return f"stall rule (pointing {1e6 * stall[1]:.0f} um)"
    if phase == "plan":
        smallest = planner.settings.min_amplitude * planner.peak
        return (f"plan empty: {int(np.sum(planner.plan >= smallest))} sites planned >= min amplitude"
                f" after dropping unsafe ones, {int(planner.allowed.sum())} centres still allowed,"
                f" last plan max {planner.plan.max() / planner.peak:.3f} of peak")
    return "pass found no pulse"


def _safe_sites(planner, heights, plan) -> int:
    """Lattice sites of ``plan`` whose safe amplitude on ``heights`` is at least min_amplitude (capped by the plan)."""
    s, smallest = planner.settings, planner.settings.min_amplitude * planner.peak
    radius = int(np.ceil(planner.model_beam.support_radius(1e-6 * planner.peak) / planner.dx))
    count = 0
    for i, j in zip(*np.nonzero(plan >= smallest)):
        row, col = i * planner.stride, j * planner.stride
        rows = slice(max(row - radius, 0), row + radius + 1)
        cols = slice(max(col - radius, 0), col + radius + 1)
        s_sq = (planner.x[cols][None, :] - planner.x[col]) ** 2 + (planner.y[rows][:, None] - planner.y[row]) ** 2
        room = heights[rows, cols] - planner.floor[rows, cols]
        safe = safe_amplitude(planner.model_beam, s_sq.ravel(), room.ravel(), planner.peak, gain=planner.safe_gain(),
                              tolerance=s.depth_tolerance, core=s.core)
        count += min(safe, plan[i, j]) >= smallest
    return int(count)


def diagnose(settings: dict, lesion: str, randomised: bool = False, sigma_scale: float = 1.0) -> None:
    """Print the record of the module docstring for one episode of ``resect`` (ResectSettings ``settings``)."""
    from lasersim.envs.resect_command import run_resection
    from lasersim.envs.resection_task import ResectionTask
    from lasersim.envs.surgery import LaserSurgery
    from lasersim.planners.deconvolution import CraterDeconvolution
    from lasersim.planners.resect_policy import ResectPolicy

    surgery = LaserSurgery(arm="none")
    if sigma_scale != 1.0:
        narrow = surgery.beam.with_width_scale(sigma_scale)
        surgery.use_profiles(beam=narrow, tissue_beam=narrow)
    task = ResectionTask(surgery, {"randomize": randomised}, split="train")
    if sigma_scale != 1.0:
        task.tissue_base = surgery.tissue_beam
    policy = ResectPolicy(**settings)
    passes, log = [], {}
    act = policy.act

    def over(planner, heights) -> float:
        return 1e9 * planner.dx**2 * float(np.sum(np.maximum(planner.boundary_floor - heights, 0.0)))

    def recorded(view):
        planner = policy.planner
        if "stalled" not in vars(planner):  # the episode's new planner
            _record_stall_rule(planner, log)
        before = _phase(planner)
        log.pop("stall", None)
        command = act(view)
        if not hasattr(planner, "floor"):
            return command
        heights = np.asarray(view.heights[planner.window])
        if not passes or passes[-1]["phase"] != before:
            passes.append({"phase": before, "pulses": 0, "over_start": over(planner, heights), "amplitudes": []})
        current = passes[-1]
        current["over_end"] = over(planner, heights)
        current["residual_mm3"] = 1e9 * planner.dx**2 * planner.residual(heights)
        after = "finished" if planner.finished else _phase(planner)
        if command.amplitude > 1e-8 and after == before:
            current["pulses"] += 1
            current["amplitudes"].append(command.amplitude / planner.peak)
        if after != before:
            current["ended"] = _why_ended(planner, before, log.get("stall"))
            if after != "finished":  # the first pulse of the next pass was fired by this same call
                passes.append({"phase": after, "pulses": 1, "over_start": over(planner, heights),
                               "amplitudes": [command.amplitude / planner.peak], "over_end": over(planner, heights)})
        log["heights"] = heights
        log.setdefault("pristine", heights.copy())  # the first view: no pulse yet
        return command

    policy.act = recorded
    summary, _ = run_resection(task, policy, 0, lesion)
    planner = policy.planner
    print(f"== {lesion}: "
          f"completeness {summary['completeness']:.3f}, over-cut {100 * summary['overcut_fraction']:.2f} %, "
          f"pulses {summary['n_pulses']} of budget {summary['budget']}, target {1e9 * planner.target_volume:.2f} mm^3")
    for p in passes:
        amps = np.array(p["amplitudes"]) if p["amplitudes"] else np.zeros(1)
        print(f"  {p['phase']:8s} pulses {p['pulses']:4d}  amplitude/peak median {np.median(amps):.3f} "
              f"max {amps.max():.3f}  over-cut +{p['over_end'] - p['over_start']:.3f} mm^3  "
              f"residual at end {p.get('residual_mm3', float('nan')):.2f} mm^3  ended: {p.get('ended', '-')}")
    heights = log["heights"]
    residual = np.where(planner.footprint, np.maximum(heights - planner.floor, 0.0), 0.0)
    distance = distance_transform_edt(planner.footprint) * planner.dx * 1e3
    pristine = log["pristine"]
    thickness = 1e3 * np.where(planner.footprint, pristine - planner.boundary_floor, 0.0)
    total = residual.sum()
    for low, high in ((0, 0.5), (0.5, 1.0), (1.0, 2.0), (2.0, 99)):
        part = residual[(distance > low) & (distance <= high)].sum() / total if total else 0.0
        print(f"  residual within {low}-{high} mm of the footprint edge: {100 * part:.0f} %")
    for low, high in ((0, 0.3), (0.3, 0.6), (0.6, 1.0), (1.0, 99)):
        sel = (thickness > low) & (thickness <= high)
        part = residual[sel].sum() / total if total else 0.0
        mean = 1e3 * residual[sel].mean() if sel.any() else 0.0
        print(f"  residual where the target is {low}-{high} mm thick: {100 * part:.0f} % "
              f"(columns {int(sel.sum())}, their residual {mean:.3f} mm mean)")
    fresh = CraterDeconvolution(planner.solver.kernel, planner.allowed.shape, planner.settings.overcut_weight,
                                None)
    plan = fresh.solve(planner.wanted(heights), upper=planner.peak, iterations=planner.settings.iterations)
    print(f"  fresh plan on the final surface (every centre): {_safe_sites(planner, heights, plan)} safe sites "
          f"of {int(np.sum(plan >= planner.settings.min_amplitude * planner.peak))} planned; "
          f"max {plan.max() / planner.peak:.3f} of peak")


def _run(args: argparse.Namespace) -> int:
    from lasersim.envs.resection_target import lesion_spec

    for name, flag in (("RANDOMISED", "--randomised"), ("SIGMA_SCALE", "--sigma-scale")):
        if name in os.environ:  # the script's old interface: refused rather than silently ignored
            raise ConfigError(f"the environment variable {name} is no longer read; pass {flag}")
    settings = parse_json(args.settings, "SETTINGS_JSON")
    ResectSettings.from_mapping(settings)
    scale = as_positive(args.sigma_scale, "--sigma-scale")
    if scale > MAX_SIGMA_SCALE:
        raise ParameterError(f"--sigma-scale must be at most {MAX_SIGMA_SCALE:g}, got {scale:.3g}")
    for name in args.lesions:
        lesion_spec(name)
    for name in args.lesions:
        diagnose(settings, name, args.randomised, scale)
    return 0


def main(argv: list[str] | None = None) -> int:
    """The command line of the module docstring; returns the exit code."""
    parser = argparse.ArgumentParser(prog="resect_diagnosis.py", description=__doc__.splitlines()[0])
    parser.add_argument("settings", metavar="SETTINGS_JSON", help="ResectSettings fields, SI units ('{}': defaults)")
    parser.add_argument("lesions", metavar="LESION", nargs="+", help="train_SEED (or a test lesion's name)")
    parser.add_argument("--randomised", action="store_true", help="the env's domain randomisation on")
    parser.add_argument("--sigma-scale", type=float, default=1.0, help="the crater's width scale (default 1)")
    args = parser.parse_args(argv)
    return run_guarded(parser.prog, lambda: _run(args))


if __name__ == "__main__":
    sys.exit(main())
