"""The checks a plan passes before any work (experiment/plan.py), each error naming the key to fix:
references between datasets, cells and comparisons; training configs and their overrides; the
ratio against the data a cell reads; episode subsets against what the build makes; evaluation
trials; and the seeds: every evaluation's starts are disjoint from the training episodes' starts
(the builds' trial seeds) and from the selection's validation starts, computed here from the seeds
as ``egohumanoid eval`` and ``egohumanoid dataset build`` derive them (``egohumanoid eval`` checks
the same again against each checkpoint's recorded starts, eval/seeds.py).
"""

from __future__ import annotations

import dataclasses

from egohumanoid.config import ConfigError


def required_keys(cls, d: dict, where: str) -> None:
    """ConfigError naming the first field of ``cls`` without a default that ``d`` lacks."""
    if not isinstance(d, dict):
        return
    for f in dataclasses.fields(cls):
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING and f.name not in d:
            raise ConfigError(f"{where}: missing key '{f.name}'")


def training_starts(ds) -> set[tuple[str, int]]:
    """{(style, trial seed)} of every episode a dataset build makes (dataset/build.py's seeds)."""
    from egohumanoid.dataset.build import HUMAN_SEED_OFFSET, human_styles
    from egohumanoid.tasks.config import default_config

    base = ds.seed * 100_000
    lab = default_config().family(ds.task).styles("lab")[0]
    out = {(lab, base + i) for i in range(ds.robot_episodes)}
    if ds.human_episodes:
        st = human_styles(ds.task, ds.human_styles)
        out |= {(st[j % len(st)], base + HUMAN_SEED_OFFSET + j) for j in range(ds.human_episodes)}
    return out


def _starts(task: str, scene: str, seed: int, n: int) -> set[tuple[str, int]]:
    from egohumanoid.eval.starts import trial_starts

    return {(s.style, s.trial_seed) for s in trial_starts(task, scene, seed, n)}


def _check_config(cell, where: str) -> None:
    from egohumanoid.learn.train_cli import build_config

    sets = [f"{k}={_yaml(v)}" for k, v in cell.set.items()]
    try:
        cfg = build_config(cell.config, sets, [])
    except (ConfigError, ValueError) as e:
        raise ConfigError(f"{where}.config/set: {e}") from None
    if "datasets" in cell.set or "subsets" in cell.set or "seed" in cell.set:
        raise ConfigError(f"{where}.set: datasets, subsets and seed come from the cell's data and seeds; remove them")
    r, h = cfg.ratio
    kinds = {ref.kind for ref in cell.data}
    if r > 0 and "robot" not in kinds:
        raise ConfigError(f"{where}.data: ratio {r}:{h} draws robot samples, but the cell reads no robot data")
    if h > 0 and "human" not in kinds:
        raise ConfigError(f"{where}.data: ratio {r}:{h} draws human samples, but the cell reads no human data")
    if h == 0 and "human" in kinds or r == 0 and "robot" in kinds:
        raise ConfigError(f"{where}.data: ratio {r}:{h} never samples one of the kinds it reads; drop it or fix ratio")


def _yaml(v) -> str:
    import yaml

    return yaml.safe_dump(v, default_flow_style=True).strip().removesuffix("...").strip()


def check_plan(plan, where: str) -> None:
    from egohumanoid.dataset.build import human_styles
    from egohumanoid.experiment.plan import FIGURES, MIN_EVAL_TRIALS
    from egohumanoid.tasks.config import FAMILIES, check_task

    for name, ds in plan.datasets.items():
        w = f"{where}:datasets.{name}"
        try:
            check_task(ds.task)
        except ConfigError as e:
            raise ConfigError(f"{w}.task: {e}") from None
        if ds.robot_episodes < 0 or ds.human_episodes < 0 or ds.robot_episodes + ds.human_episodes == 0:
            raise ConfigError(f"{w}: robot_episodes and human_episodes must be >= 0, not both 0")
        if ds.human_view not in ("aligned", "raw"):
            raise ConfigError(f"{w}.human_view: aligned or raw, got '{ds.human_view}'")
        if ds.human_view == "raw" and (ds.robot_episodes or not ds.human_episodes):
            raise ConfigError(
                f"{w}.human_view: raw re-exports human episodes only; give human_episodes, no robot_episodes"
            )
        if ds.human_episodes:
            try:
                human_styles(ds.task, ds.human_styles)
            except ValueError as e:
                raise ConfigError(f"{w}.human_styles: {e}") from None
    names = [c.name for c in plan.cells]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ConfigError(f"{where}:cells: names {dup} given twice; each cell needs its own name")
    for i, c in enumerate(plan.cells):
        w = f"{where}:cells[{i}] ({c.name})"
        if not c.name.replace("_", "").replace("-", "").isalnum():
            raise ConfigError(f"{w}.name: letters, digits, '_' and '-' only (a folder name)")
        try:
            check_task(c.task)
        except ConfigError as e:
            raise ConfigError(f"{w}.task: {e}") from None
        if not c.data:
            raise ConfigError(f"{w}.data: a cell trains on at least one dataset")
        if not c.seeds:
            raise ConfigError(f"{w}.seeds: at least one training seed")
        train: set = set()
        for j, ref in enumerate(c.data):
            wr = f"{w}.data[{j}]"
            if ref.dataset not in plan.datasets:
                raise ConfigError(f"{wr}.dataset: '{ref.dataset}' is not one of datasets ({', '.join(plan.datasets)})")
            ds = plan.datasets[ref.dataset]
            if ds.task != c.task:
                raise ConfigError(f"{wr}.dataset: '{ref.dataset}' is {ds.task} data, the cell's task is {c.task}")
            if ref.kind not in ("robot", "human"):
                raise ConfigError(f"{wr}.kind: robot or human, got '{ref.kind}'")
            have = ds.robot_episodes if ref.kind == "robot" else ds.human_episodes
            if have == 0:
                raise ConfigError(f"{wr}.kind: dataset '{ref.dataset}' builds no {ref.kind} episodes")
            if ref.episodes > have:
                raise ConfigError(
                    f"{wr}.episodes: {ref.episodes}, but '{ref.dataset}' builds {have} {ref.kind} episodes"
                )
            nst = 1 if ref.kind == "robot" else len(human_styles(ds.task, ds.human_styles))
            if ref.styles > nst:
                raise ConfigError(f"{wr}.styles: {ref.styles}, but '{ref.dataset}' has {nst} {ref.kind} styles")
            if ref.actions_from not in ("own", "other"):
                raise ConfigError(f"{wr}.actions_from: own or other, got '{ref.actions_from}'")
            train |= training_starts(ds)
        _check_config(c, w)
        sel: set = set()
        if c.select is not None:
            if not 1 <= c.select.trials <= 10:
                raise ConfigError(
                    f"{w}.select.trials: 1..10 (selection stays cheaper than the eval), got {c.select.trials}"
                )
            sel = _starts(c.task, "lab", c.select.seed, c.select.trials)
            if sel & train:
                raise ConfigError(f"{w}.select.seed: {c.select.seed} gives validation starts the cell trains on")
        if not c.evals:
            raise ConfigError(f"{w}.evals: at least one evaluation")
        en = [e.name for e in c.evals]
        if len(set(en)) != len(en):
            raise ConfigError(f"{w}.evals: names {en} must be unique")
        for k, e in enumerate(c.evals):
            we = f"{w}.evals[{k}] ({e.name})"
            if e.scene not in FAMILIES:
                raise ConfigError(f"{we}.scene: one of {', '.join(FAMILIES)}, got '{e.scene}'")
            if e.trials < MIN_EVAL_TRIALS:
                raise ConfigError(f"{we}.trials: at least {MIN_EVAL_TRIALS}, got {e.trials}")
            if e.time_limit_s is not None and not e.time_limit_s > 0:
                raise ConfigError(f"{we}.time_limit_s: > 0 s, got {e.time_limit_s}")
            if c.select is not None and e.seed == c.select.seed:
                raise ConfigError(f"{we}.seed: {e.seed} is the selection seed; an eval needs its own seed")
            mine = _starts(c.task, e.scene, e.seed, e.trials)
            for what, seen in (("trained", train), ("selected", sel)):
                both = mine & seen
                if both:
                    raise ConfigError(
                        f"{we}.seed: {len(both)} of its starts are starts the cell is {what} on "
                        f"(e.g. {sorted(both)[0]}); choose another eval seed"
                    )
    methods = {c.method for c in plan.cells}
    cn = [c.name for c in plan.comparisons]
    if len(set(cn)) != len(cn):
        raise ConfigError(f"{where}:comparisons: names {cn} must be unique")
    for i, cmp in enumerate(plan.comparisons):
        w = f"{where}:comparisons[{i}] ({cmp.name})"
        for key in ("baseline", "treatment"):
            m = getattr(cmp, key)
            if m not in methods:
                raise ConfigError(f"{w}.{key}: '{m}' is no cell's method ({', '.join(sorted(methods))})")
        if cmp.expect not in ("", "greater", "less"):
            raise ConfigError(f"{w}.expect: greater or less (B against A), got '{cmp.expect}'")
        if not cmp.paper and not cmp.expect:
            raise ConfigError(
                f"{w}: give the paper's numbers (paper: {{task: [A, B]}}) or the expected direction (expect)"
            )
        cmp_tasks = sorted({c.task for c in plan.cells if c.method in (cmp.baseline, cmp.treatment)})
        for t in cmp.tasks:
            if t not in cmp_tasks:
                raise ConfigError(
                    f"{w}.tasks: '{t}' has no {cmp.baseline} / {cmp.treatment} cells ({', '.join(cmp_tasks)})"
                )
        if cmp.metric.startswith("stage:"):
            from egohumanoid.tasks.scene import STAGES

            k = cmp.metric.split(":", 1)[1]
            n = min(len(STAGES[t]) for t in (cmp.tasks or cmp_tasks))
            if not k.isdigit() or not 1 <= int(k) <= n:
                raise ConfigError(
                    f"{w}.metric: stage:K with K in 1..{n} (the tasks' stages, in order), got '{cmp.metric}'"
                )
        elif cmp.metric not in ("score", "success"):
            raise ConfigError(f"{w}.metric: score, success or stage:K, got '{cmp.metric}'")
        if not any(cmp.eval in [e.name for e in c.evals] for c in plan.cells if c.method == cmp.baseline):
            raise ConfigError(f"{w}.eval: no {cmp.baseline} cell has an evaluation '{cmp.eval}'")
        seeds = {
            e.seed
            for c in plan.cells
            if c.method in (cmp.baseline, cmp.treatment)
            for e in c.evals
            if e.name == cmp.eval
        }
        per_task = {}
        for c in plan.cells:
            for e in c.evals:
                if e.name == cmp.eval and c.method in (cmp.baseline, cmp.treatment):
                    per_task.setdefault(c.task, set()).add(e.seed)
        for task in sorted({c.task for c in plan.cells}):
            for m, where in ((cmp.baseline, {}), (cmp.treatment, cmp.where)):
                cells = [
                    c.name
                    for c in plan.cells
                    if c.task == task and c.method == m and all(c.group.get(k, v) == v for k, v in where.items())
                ]
                if len(cells) > 1:
                    raise ConfigError(f"{w}.where: method {m} on {task} matches cells {cells}; narrow it to one")
        if any(len(s) > 1 for s in per_task.values()):
            raise ConfigError(
                f"{w}.eval: '{cmp.eval}' has several seeds {sorted(seeds)}; a paired comparison needs one"
            )
    for f in plan.figures:
        if f not in FIGURES:
            raise ConfigError(f"{where}:figures: '{f}' is not one of {', '.join(FIGURES)}")
