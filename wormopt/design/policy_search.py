"""``method=policy``: a pretrained family policy designs one problem under ``method.max_evaluations``.

Order of evaluation: the policy's greedy choice first (argmax at every pick); then the most probable configurations of a
beam of ``method.design.beam`` over its probabilities, most probable first (distinct by construction, deterministic);
with ``method.design.local_search``, a swap descent from the best of those until no swap improves, in
``method.design.swap_order``: the policy's (its most probable unevaluated swaps first, ``method.design.swap_batch`` at a
time, moving on the first batch that improves), adjacent (the same, the swaps that move a run's end next to a run first)
or all (greedy's, as ``method=block`` after its blocks); with ``method.design.pattern``, each improving step of an
ordered descent is followed by the same swap a segment further, alone (a block walks to its place one evaluation a
step); then configurations sampled from it (seeded), skipping those already evaluated, until the cap, every allowed
configuration, or ``method.design.patience`` repeats in a row (converged; but if every configuration not yet evaluated
fits in what is left of the cap, those are evaluated, most probable first, and the run ends complete); with
``method.design.reheat`` above 1, every batch of samples that brings no new configuration multiplies the sampling
temperature by it (each pick from pi ** (1 / T), the fine-tune's log pi untempered), so a sure policy's samples spread
out instead of repeating until patience ends the run. A beam before sampling: a sharp policy's samples mostly repeat its
favourite, while the beam lists the runners-up in order of the policy's belief, which is what a handful of evaluations
should be spent on.

The fine-tune: once ``method.design.finetune_after`` evaluations are spent (0: from the first batch of samples;
-1: never), the samples come from a private copy of the policy (the loaded one, cached, is never touched), and
each batch of 8 samples moves the copy by one REINFORCE step with Adam (``method.design.lr``): the loss is minus
the mean over the batch of advantage x log pi(configuration), the log-probability of its picks in increasing
order recomputed with gradients on the very observations sampling read, the advantage the batch's scores
normalised (minus their mean, over their std; a batch whose scores are all equal takes no step). Samples already
evaluated cost nothing and enter the step with their known score (they were drawn from the policy as much as the
new ones; leaving them out would bias the gradient against what the policy already likes). No torch randomness
is involved: the samples come from numpy's generator seeded by ``seed``, and each step is a function of them, so
a seed gives the same run. ``result.json`` adds ``finetune_steps`` and ``sampled_finetuned`` (evaluations
sampled from the copy after its first step). Defaults (0, lr 0.01) and what they are worth: docs/design.md
(``bench/bench_policy_finetune.py``); under the preset cap of 32 the beam and the descent spend most or all of
it.
"""

from __future__ import annotations

import copy
import functools
import math
from pathlib import Path
from typing import Callable

import numpy as np
import torch as th

from wormopt.config.method import MethodConf, SwapOrder
from wormopt.config.problem_family import DesignProblem
from wormopt.config.resolve import Problem
from wormopt.design.policy import FamilyFeatures, FamilyPolicy, logits
from wormopt.env.family import N_FEATURES, FamilyCore, Task
from wormopt.errors import ConfigError
from wormopt.model import configuration
from wormopt.model.params import WormModel
from wormopt.record.record import Status, try_read
from wormopt.search.greedy import local_search
from wormopt.search.moves import neighbours
from wormopt.search.problem import SearchProblem
from wormopt.search.result import SearchResult, run_search
from wormopt.training.torch_setup import prepare_torch

SHIPPED = Path(__file__).resolve().parent / "policies" / "default.zip"
BATCH = 8  # configurations simulated per batched call after the greedy one


def policy_file(conf: MethodConf) -> Path:
    """The model.zip ``method.policy`` names: a finished pretraining run, its model.zip, or (null) the shipped one."""
    if conf.policy is None:
        return SHIPPED
    source = Path(conf.policy)
    if source.is_file() and source.suffix == ".zip":
        return source
    record = try_read(source) if source.is_dir() else None
    if record is None or record.command != "pretrain" or record.status is not Status.done:
        raise ConfigError(f"method.policy={source}: not a finished pretraining run (wormopt pretrain, status done)")
    if not (source / "model.zip").is_file():
        raise ConfigError(f"method.policy={source}: the run has no model.zip")
    return source / "model.zip"


def load_policy(path: Path) -> FamilyPolicy:
    """The family policy in ``path``; one line if it is not one or reads other inputs than this wormopt builds.
    Loaded once per file version (the run's check and the search read the same file)."""
    return _load(str(path), path.stat().st_mtime_ns)


@functools.lru_cache(maxsize=4)
def _load(name: str, version: int) -> FamilyPolicy:  # version: the file's mtime, part of the cache key
    from wormopt.training.two_rate import TwoRateMaskablePPO

    path = Path(name)
    try:
        policy = TwoRateMaskablePPO.load(path, device="cpu").policy
    except Exception as exc:  # a zip that is no SB3 model, or a class it names that does not exist
        raise ConfigError(f"method.policy={path}: cannot be loaded as a policy ({type(exc).__name__})") from None
    if not isinstance(policy, FamilyPolicy) or not isinstance(policy.features_extractor, FamilyFeatures):
        raise ConfigError(
            f"method.policy={path}: a {type(policy).__name__} (wormopt train) reads one problem's observation, "
            "not a problem's segments: pretrain one with wormopt pretrain"
        )
    inputs = policy.features_extractor.convs[0].in_channels
    if inputs != N_FEATURES:
        raise ConfigError(
            f"method.policy={path}: reads {inputs} inputs per segment, this wormopt gives {N_FEATURES}: pretrain again"
        )
    policy.set_training_mode(False)
    return policy


def design_problem(problem: Problem) -> DesignProblem:
    """The problem in the policy's terms; one line where the policy cannot read it."""
    c, model = problem.constraint, problem.model
    if c.budget is None:
        raise ConfigError("method=policy picks exactly k segments: set budget=k")
    if model.gait.phase != "index":
        raise ConfigError(
            f"gait.phase={model.gait.phase}: the policy reads each segment's phase as j dphi (gait.phase=index)"
        )
    waves = model.gait.phase_step(model.n) * model.n / (2 * math.pi)
    d = model.dynamics
    return DesignProblem(model.n, c.budget, tuple(sorted(c.masked)), waves, model.gait.f, model.gait.a, d.mu, d.beta)


def check(conf: MethodConf, problem: Problem) -> None:
    """``method.design``'s settings, the problem against what the policy reads, and ``method.policy``'s file."""
    for key in ("beam", "patience", "swap_batch"):
        value = getattr(conf.design, key)
        if value < 1:
            raise ConfigError(f"method.design.{key}={value} is invalid: must be >= 1")
    if conf.design.finetune_after < -1:
        after = conf.design.finetune_after
        raise ConfigError(f"method.design.finetune_after={after} is invalid: must be >= 0, or -1 (no fine-tune)")
    if not (math.isfinite(conf.design.lr) and conf.design.lr > 0):
        raise ConfigError(f"method.design.lr={conf.design.lr} is invalid: must be finite and > 0")
    if not (math.isfinite(conf.design.reheat) and conf.design.reheat >= 1):
        raise ConfigError(f"method.design.reheat={conf.design.reheat} is invalid: must be finite and >= 1 (1: never)")
    design_problem(problem)
    load_policy(policy_file(conf))


class Designer:
    """The policy posed on one problem: its probabilities over the next pick from any partial configuration."""

    def __init__(self, policy: FamilyPolicy, problem: DesignProblem, model: WormModel) -> None:
        self.policy, self.problem = policy, problem
        self.task = Task.of(problem, model)  # its cache stays unused: the search problem counts the evaluations

    def core(self, picked: np.ndarray) -> FamilyCore:
        """A core whose copies are the partial configurations ``picked`` (B, N), picked in increasing order."""
        core = FamilyCore([self.task], len(picked))
        core.chosen[...] = picked
        n_picked = picked.sum(axis=1)
        core.last[...] = np.where(n_picked > 0, picked.shape[1] - 1 - np.argmax(picked[:, ::-1], axis=1), -1)
        core.remaining[...] = self.problem.budget - n_picked
        core.steps[...] = n_picked
        return core

    def log_probs(self, core: FamilyCore) -> np.ndarray:
        """(B, N) log-probabilities of the next pick; -inf where not allowed."""
        obs = th.as_tensor(core.observe())
        masks = th.as_tensor(core.action_masks())
        return th.log_softmax(logits(self.policy, obs, masks), dim=1).double().numpy()

    def beam(self, width: int) -> list[np.ndarray]:
        """Up to ``width`` complete configurations, most probable first (ties: the earlier beam entry, then the
        lower segment); width 1 is the greedy choice."""
        n = self.problem.n_segments
        picked = np.zeros((1, n), dtype=bool)
        score = np.zeros(1)
        for _ in range(self.problem.budget):
            lp = score[:, None] + self.log_probs(self.core(picked))
            flat = np.flatnonzero(np.isfinite(lp.ravel()))
            order = flat[np.lexsort((flat, -lp.ravel()[flat]))][:width]  # stable: by score, then index
            rows, cols = np.divmod(order, n)
            picked = picked[rows].copy()
            picked[np.arange(len(rows)), cols] = True
            score = lp[rows, cols]
        return list(picked)

    def log_prob(self, rows: np.ndarray, grad: bool = False) -> th.Tensor:
        """(B,) log pi of complete configurations ``rows`` (B, N): the sum over their picks, in increasing order,
        of log pi(pick | the picks before); the observations are those sampling reads."""
        count, n = rows.shape
        k = self.problem.budget
        picks = np.array([np.flatnonzero(r) for r in rows]).reshape(count, k)
        partial = np.zeros((k, count, n), dtype=bool)  # [t]: the first t picks of every row
        for t in range(1, k):
            partial[t] = partial[t - 1]
            partial[t, np.arange(count), picks[:, t - 1]] = True
        core = self.core(partial.reshape(-1, n))
        obs, masks = th.as_tensor(core.observe()), th.as_tensor(core.action_masks())
        lp = th.log_softmax(logits(self.policy, obs, masks, grad=grad), dim=1)
        chosen = lp.gather(1, th.as_tensor(picks.T.reshape(-1, 1)))  # row t * count + b: pick t of row b
        return chosen.view(k, count).sum(dim=0)

    def most_probable_first(self, rows: np.ndarray) -> np.ndarray:
        """Complete configurations ``rows`` (B, N) sorted by :meth:`log_prob`, highest first (ties: row order)."""
        return rows[np.argsort(-self.log_prob(rows).numpy(), kind="stable")]

    def sample(self, count: int, rng: np.random.Generator, temperature: float = 1.0) -> np.ndarray:
        """``count`` configurations drawn from the policy (B, N), each pick from pi ** (1 / temperature)."""
        picked = np.zeros((count, self.problem.n_segments), dtype=bool)
        for _ in range(self.problem.budget):
            p = np.exp(self.log_probs(self.core(picked)) / temperature)
            cdf = np.cumsum(p, axis=1)
            j = np.argmax(cdf > rng.random(count)[:, None] * cdf[:, -1:], axis=1)
            picked[np.arange(count), j] = True
        return picked


class FineTune:
    """A private copy of the designer's policy, moved by one REINFORCE step per batch of samples (module docstring)."""

    def __init__(self, designer: Designer, lr: float) -> None:
        self.designer = copy.copy(designer)  # the same problem and task, its own policy
        self.designer.policy = copy.deepcopy(designer.policy)
        self.optimizer = th.optim.Adam(self.designer.policy.parameters(), lr=lr)
        self.steps = 0

    def log_prob(self, rows: np.ndarray) -> th.Tensor:
        """(B,) log pi of ``rows`` under the copy, with gradients (:meth:`Designer.log_prob`)."""
        return self.designer.log_prob(rows, grad=True)

    def step(self, rows: np.ndarray, scores: np.ndarray) -> None:
        """One step of REINFORCE on ``rows`` (B, N) with their ``scores`` (B,) normalised; none if all equal."""
        std = float(scores.std())
        if not (math.isfinite(std) and std > 0):
            return
        advantage = th.as_tensor((scores - scores.mean()) / std, dtype=th.float32)
        loss = -(advantage * self.log_prob(rows)).mean()
        self.optimizer.zero_grad()
        loss.backward()
        self.optimizer.step()
        self.steps += 1


def _evaluate(searched: SearchProblem, rows: np.ndarray, *notes: str) -> None:
    """Evaluate ``rows``, counting in each ``notes[note]`` the evaluations they cost (the cap may cut the batch)."""
    before = searched.evaluations
    try:
        searched.evaluate(rows)
    finally:
        for note in notes:
            searched.notes[note] += searched.evaluations - before


def _evaluate_in_batches(searched: SearchProblem, rows: np.ndarray, note: str) -> None:
    """Evaluate ``rows`` in order, ``BATCH`` to a simulator call, counting them in ``notes[note]``."""
    for start in range(0, len(rows), BATCH):
        _evaluate(searched, rows[start : start + BATCH], note)


def adjacent_swaps(current: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """(B,) True where row b is ``current`` with the end of a run of active segments moved next to a run: a run
    shifted by one, or a segment moved from one run's end to another's (the moves of a blocky configuration)."""
    padded = np.pad(current, 1)
    run_end = ~padded[:-2] | ~padded[2:]  # (N,): an idle (or out-of-body) segment on either side
    next_to_run = padded[:-2] | padded[2:]
    removed = np.argmax(current & ~rows, axis=1)
    added = np.argmax(rows & ~current, axis=1)
    return run_end[removed] & next_to_run[added]


def pattern_move(before: np.ndarray, after: np.ndarray, free: np.ndarray) -> np.ndarray | None:
    """The swap that repeats the one from ``before`` to ``after`` a segment further (Hooke and Jeeves' pattern
    move): the added segment one further from its run (or on in the direction it moved, if it is alone), the run
    that lost a segment losing the next one; None where that is not an allowed swap of ``after``."""
    out, into = int(np.flatnonzero(before & ~after)[0]), int(np.flatnonzero(after & ~before)[0])
    n = len(after)

    def on(i: int) -> bool:
        return 0 <= i < n and bool(after[i])

    step_in = 1 if on(into - 1) else -1 if on(into + 1) else int(np.sign(into - out))
    step_out = 1 if on(out + 1) else -1 if on(out - 1) else 0
    nxt_out, nxt_in = out + step_out, into + step_in
    if step_out == 0 or not (on(nxt_out) and 0 <= nxt_in < n and free[nxt_in] and not after[nxt_in]):
        return None
    row = after.copy()
    row[nxt_out], row[nxt_in] = False, True
    return row


def ordered_descent(
    designer: Designer,
    searched: SearchProblem,
    current: np.ndarray,
    batch_size: int,
    adjacent_first: bool = False,
    pattern: bool = False,
) -> None:
    """First-improvement swap descent from ``current``: its unevaluated swaps in order of the policy's
    log-probability (with ``adjacent_first``, the :func:`adjacent_swaps` first), ``batch_size`` at a time; the
    best of the first batch that beats ``current`` becomes the current one, and with ``pattern`` the
    :func:`pattern_move` of that step is evaluated next, alone, and taken if it is better still. Ends when every
    swap of the current configuration is evaluated and none beats it."""
    score = searched.score[configuration.format(current)]
    free = ~searched.constraint.mask_vector()
    previous: np.ndarray | None = None
    while True:
        repeat = pattern_move(previous, current, free) if pattern and previous is not None else None
        if repeat is not None and not searched.seen(repeat):
            (value,) = searched.evaluate(repeat[None])
            if value > score:
                previous, current, score = current, repeat, float(value)
                continue
        cand = np.array([c for c in neighbours(current, searched.constraint) if not searched.seen(c)])
        if len(cand) == 0:
            return
        cand = designer.most_probable_first(cand)
        if adjacent_first:
            cand = cand[np.argsort(~adjacent_swaps(current, cand), kind="stable")]
        for start in range(0, len(cand), batch_size):
            batch = cand[start : start + batch_size]
            scores = searched.evaluate(batch)
            i = int(np.argmax(scores))
            if scores[i] > score:
                previous, current, score = current, batch[i], float(scores[i])
                break
        else:
            return


def run(designer: Designer, searched: SearchProblem, conf: MethodConf, seed: int) -> None:
    """Evaluate greedy, then beam, then samples (see the module docstring); StopSearch or return (converged)."""
    greedy = designer.beam(1)[0]
    searched.notes.update(
        greedy_config=configuration.format(greedy),
        from_beam=0,
        sampled=0,
        finetune_steps=0,
        sampled_finetuned=0,
        enumerated=0,
    )
    searched.evaluate(greedy[None])
    beam = np.array([c for c in designer.beam(conf.design.beam) if not searched.seen(c)])
    _evaluate_in_batches(searched, beam, "from_beam")
    if conf.design.local_search and searched.best_config:  # the swaps around its best guess, before samples
        best = configuration.parse(searched.best_config, searched.constraint.n_segments)
        before = searched.evaluations
        try:
            if conf.design.swap_order != SwapOrder.all:
                adjacent = conf.design.swap_order == SwapOrder.adjacent
                ordered_descent(designer, searched, best, conf.design.swap_batch, adjacent, conf.design.pattern)
            else:
                local_search(searched, best)
        finally:
            searched.notes["from_local_search"] = searched.evaluations - before
    rng = np.random.default_rng(seed)
    after, tune = conf.design.finetune_after, None
    repeats, temperature = 0, 1.0
    while repeats < conf.design.patience:
        if tune is None and 0 <= after <= searched.evaluations:
            tune = FineTune(designer, conf.design.lr)
        rows = (tune.designer if tune else designer).sample(BATCH, rng, temperature)
        fresh: list[np.ndarray] = []
        for row in rows:
            if searched.seen(row) or any((row == f).all() for f in fresh):
                repeats += 1
            else:
                repeats = 0
                fresh.append(row)
        if fresh:
            _evaluate(searched, np.array(fresh), "sampled", *(["sampled_finetuned"] if tune and tune.steps else []))
        else:  # a sure policy repeats itself: flatten its samples (and the copy's) until they bring new ones
            temperature *= conf.design.reheat
        if tune:
            tune.step(rows, np.array([searched.score[configuration.format(r)] for r in rows]))
            searched.notes["finetune_steps"] = tune.steps
    enumerate_rest(designer, searched)


def enumerate_rest(designer: Designer, searched: SearchProblem) -> None:
    """When the samples have converged but every allowed configuration not yet evaluated fits in what remains of
    the cap, evaluate them, most probable first: the run ends ``complete``, at the optimum, rather than
    ``converged`` short of a configuration it could have afforded (a small problem's samples repeat long before
    they have met every configuration)."""
    rest = searched.n_configurations - searched.allowed_seen
    if rest > searched.remaining:
        return
    unseen = np.array([c for c in searched.constraint.configurations() if not searched.seen(c)])
    _evaluate_in_batches(searched, designer.most_probable_first(unseen), "enumerated")


def searcher(
    problem: Problem, conf: MethodConf, torch_threads: int
) -> Callable[[SearchProblem, MethodConf, int], SearchResult]:
    """The search a runner calls for ``problem`` under ``method.policy`` (as wormopt.search.result.search for the
    classical methods); ``torch_threads`` is ``ppo.torch_threads``."""
    # as in training (ppo.torch_threads, 1 by default): the policy's convolutions are tiny, and on a loaded 2-core
    # machine a second torch thread made each conv1d many times slower (bench/bench_design.py measured it)
    prepare_torch(torch_threads)
    path = policy_file(conf)
    policy = load_policy(path)
    posed, model = design_problem(problem), problem.model

    def search(searched: SearchProblem, method: MethodConf, seed: int) -> SearchResult:
        designer = Designer(policy, posed, model)
        return run_search(
            searched, "policy", seed, lambda: run(designer, searched, method, int(seed)), {"policy": str(path)}
        )

    return search
