"""Success against FOAs read a decision: the acting tree's size and tests varied on one teacher.

Trains the e-puck defaults (teacher-student, docs/epuck.md 'Training') once, keeps the last
fit's experience and teacher, then extracts from that teacher students of several sizes
(``--leaves``) with multiway and binary tests (``--splits``), each decision weighted
uniformly or by its Q gap (``--weightings``; learner/teacher.py), and evaluates each greedily
from the held-out starts, beside the teacher's own greedy policy (which reads the whole
grid). Writes ``model.json`` (the trained tree), ``tradeoff.json`` and ``tradeoff.png``
(success with its 95 % interval against the FOAs a decision reads, the current and the
previous image's counted) in ``--out``; docs/epuck.md, 'How many FOAs', shows the figure.

    python scripts/tradeoff_epuck.py --out runs/tradeoff                  # about 15 minutes
    python scripts/tradeoff_epuck.py --max-iterations 2 --max-episodes 6 --leaves 5,20 --starts 4
"""

from __future__ import annotations

import argparse
import json
from contextlib import nullcontext
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from tqdm.auto import tqdm  # noqa: E402

from experiments.epuck import EPUCK_AGENT_DEFAULTS, EpuckTask, rates  # noqa: E402
from experiments.probe_epuck import parse_list  # noqa: E402
from learner import AgentConfig, SaccadeTreeAgent  # noqa: E402
from learner.config import STUDENT_SPLITS, STUDENT_WEIGHTINGS  # noqa: E402
from learner.pool import WorkerPool, usable_cores  # noqa: E402
from learner.teacher import TeacherPolicy, extract  # noqa: E402


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--seed", type=int, default=0, help="training seed (default: 0)")
    parser.add_argument("--leaves", type=lambda t: parse_list(t, kind=int),
                        default=[30, 100, 300, 1000, 3000],
                        help="comma list of the students' leaf bounds (default: 30,100,300,1000,3000)")
    parser.add_argument("--weightings", type=lambda t: parse_list(t, STUDENT_WEIGHTINGS),
                        default=list(STUDENT_WEIGHTINGS),
                        help="comma list of uniform, q-gap: each decision's weight in the "
                        "extraction (default: both)")
    parser.add_argument("--splits", type=lambda t: parse_list(t, STUDENT_SPLITS),
                        default=list(STUDENT_SPLITS), help="comma list of multiway, binary (default: both)")
    parser.add_argument("--starts", type=int, default=200, help="held-out starts (default: 200)")
    parser.add_argument("--eval-seed", type=int, default=1000,
                        help="seed of the first held-out start (default: 1000)")
    parser.add_argument("--max-iterations", type=int, default=None,
                        help="tree-update phases of the training (default: the defaults')")
    parser.add_argument("--max-episodes", type=int, default=None,
                        help="episodes a phase (default: the defaults')")
    parser.add_argument("--workers", type=int, default=usable_cores(),
                        help="worker processes (default: every usable core)")
    parser.add_argument("--out", type=Path, default=Path("runs/tradeoff"), help="output folder")
    parser.add_argument("--replot", action="store_true",
                        help="only redraw tradeoff.png from the tradeoff.json in --out")
    return parser


def point(policy, kind: str, leaves, env, args, pool, weighting=None) -> dict:
    found = rates(policy, env, args.starts, args.eval_seed, pool)
    return {"kind": kind, "leaves": leaves, "weighting": weighting,
            "success_rate": found["success_rate"],
            "success_interval_95": list(found["success_interval_95"]),
            **{key: found.get(key) for key in
               ("foas_per_decision", "image_foas_per_decision", "past_foas_per_decision")}}


def plot(points: list[dict], teacher: dict, path: Path, trained: dict | None = None) -> Path:
    figure, axes = plt.subplots(figsize=(6.5, 4.2))
    lines = [(kind, weighting, marker + style) for kind, marker in (("multiway", "o"), ("binary", "s"))
             for weighting, style in (("uniform", "-"), ("q-gap", ":"))]
    for kind, weighting, marker in lines:
        mine = sorted((p for p in points if p["kind"] == kind and p["weighting"] == weighting),
                      key=lambda p: p["foas_per_decision"])
        if not mine:
            continue
        x = [p["foas_per_decision"] for p in mine]
        y = [p["success_rate"] for p in mine]
        low = [p["success_rate"] - p["success_interval_95"][0] for p in mine]
        high = [p["success_interval_95"][1] - p["success_rate"] for p in mine]
        axes.errorbar(x, y, yerr=[low, high], fmt=marker, capsize=3,
                      label=f"{kind} tests, {weighting} weights")
        for p in mine:
            below = weighting == "uniform"  # the two weightings' labels on either side
            axes.annotate(f"{p['leaves']}", (p["foas_per_decision"], p["success_rate"]),
                          textcoords="offset points", xytext=(4, -11 if below else 5), fontsize=7)
    axes.axhline(teacher["success_rate"], color="tab:green", lw=1,
                 label=f"the teacher (reads all {teacher['grid_foas']} FOAs)")
    if trained is not None:
        axes.plot(trained["foas_per_decision"], trained["success_rate"], "k*", ms=11,
                  label=f"the trained tree ({trained['leaves']} leaves, DAgger)")
    axes.set_xlabel("FOAs read a decision (the image's and the previous one's)")
    axes.set_ylabel("success from the held-out starts")
    axes.set_ylim(0, 1.02)
    axes.legend(fontsize=8, loc="lower right")
    axes.set_title("one teacher, students of several sizes (numbers: leaf bounds)", fontsize=9)
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)
    return path


def main(argv=None) -> dict:
    args = build_parser().parse_args(argv)
    if args.replot:
        result = json.loads((args.out / "tradeoff.json").read_text())
        print(f"written: {plot(result['points'][1:], result['teacher'], args.out / 'tradeoff.png', result['points'][0])}")
        return result
    settings = {**EPUCK_AGENT_DEFAULTS, "seed": args.seed, "workers": args.workers}
    for name in ("max_iterations", "max_episodes"):
        if getattr(args, name) is not None:
            settings[name] = getattr(args, name)
    config, task = AgentConfig(**settings), EpuckTask()
    args.out.mkdir(parents=True, exist_ok=True)
    env = task.make_env()
    kept = {}
    with WorkerPool(config.workers, task.make_env) if config.workers > 1 else nullcontext() as pool:
        agent = SaccadeTreeAgent(config).learn(
            env, progress=True, pool=pool,
            on_iteration=lambda learning: kept.update(experience=learning.experience_),
        )
        agent.save(args.out / "model.json")  # the trained acting tree
        experience, teacher = kept["experience"], agent.growth.teacher_
        q = teacher.q_values(experience.rows)
        tests = agent.fitted_tests_
        taught = point(TeacherPolicy(agent, teacher), "teacher", None, env, args, pool)
        taught["grid_foas"] = sum(1 for test in tests if test.kind in ("saccade", "past-saccade"))
        points = [point(agent, "trained", agent.tree_.n_leaves, env, args, pool)]
        jobs = [(kind, leaves, weighting) for kind in args.splits for weighting in args.weightings
                for leaves in args.leaves]
        for kind, leaves, weighting in tqdm(jobs, desc="students"):
            student = SaccadeTreeAgent.from_dict(agent.to_dict(memories=False))
            student.tree_, student.q_table_ = extract(
                experience, q, tests, leaves, config.fitted_min_items, weighting, kind,
                seed=config.seed,
            )
            points.append({**point(student, kind, leaves, env, args, pool, weighting),
                           "n_states": student.tree_.n_leaves,
                           "avg_depth": student.tree_.average_depth()})
    result = {"seed": args.seed, "starts": args.starts, "eval_seed": args.eval_seed,
              "decisions": len(experience), "teacher": taught, "points": points}
    (args.out / "tradeoff.json").write_text(json.dumps(result, indent=2))
    plot(points[1:], taught, args.out / "tradeoff.png", points[0])
    for p in [taught, *points]:
        print(f"{p['kind']:>8} {p.get('weighting') or '':>7} {str(p['leaves'] or ''):>5} leaves: "
              f"{p['success_rate']:.1%} "
              f"[{p['success_interval_95'][0]:.0%}, {p['success_interval_95'][1]:.0%}]"
              + (f", {p['foas_per_decision']:.2f} FOAs a decision" if p.get("foas_per_decision") else ""))
    print(f"written: {args.out / 'tradeoff.json'}, {args.out / 'tradeoff.png'}")
    return result


if __name__ == "__main__":
    main()
