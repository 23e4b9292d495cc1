"""method=policy: the greedy choice first, then the beam's most probable configurations, never a repeat, never past the
cap; bad policies refused in one line; the policy shipped in the package designs a problem."""

import json
import math

import numpy as np
import pytest
import torch as th
from settings import SHORT
from typer.testing import CliRunner

from wormopt.cli.main import app
from wormopt.config.method import MethodConf, PolicyConf, SwapOrder
from wormopt.config.problem_family import DesignProblem
from wormopt.design import policy_search
from wormopt.env.family import N_FEATURES, FamilyCore, Task
from wormopt.env.vec import BatchedVecEnv, EpisodeMonitor
from wormopt.model import configuration
from wormopt.model.params import WormModel
from wormopt.search.moves import neighbours
from wormopt.search.problem import SearchProblem, StopSearch
from wormopt.training.two_rate import TwoRateMaskablePPO

BASE = WormModel().with_(sim={"warmup_cycles": 1, "measure_cycles": 1})
PROBLEM = DesignProblem(8, 3, (4,), 1.0, 1.335, 0.3, 0.4, 5.0)  # C(7, 3) = 35 configurations
CLI_PROBLEM = [*SHORT, "dynamics.n_segments=8", "budget=3", "mask.segments=[4]"]


@pytest.fixture(scope="module")
def policy_zip(tmp_path_factory):
    """An untrained family policy saved as a pretraining run saves it (weights seeded, no simulation)."""
    from wormopt.design.policy import FamilyPolicy

    th.manual_seed(0)
    env = EpisodeMonitor(BatchedVecEnv(FamilyCore([Task.of(PROBLEM, BASE)], 2, 12)))
    path = tmp_path_factory.mktemp("policy") / "model.zip"
    TwoRateMaskablePPO(FamilyPolicy, env, n_steps=8, batch_size=16, seed=0, device="cpu").save(path)
    return path


def designer(path):
    return policy_search.Designer(policy_search.load_policy(path), PROBLEM, BASE)


def log_prob(d, config):
    """The policy's log-probability of picking ``config``'s segments in increasing order."""
    total, picked = 0.0, np.zeros(PROBLEM.n_segments, dtype=bool)
    for j in np.flatnonzero(config):
        total += d.log_probs(d.core(picked[None]))[0, j]
        picked[j] = True
    return total


def test_the_beam_lists_distinct_configurations_most_probable_first_and_width_1_is_greedy(policy_zip):
    d = designer(policy_zip)
    greedy, picked = d.beam(1)[0], np.zeros(8, dtype=bool)
    for _ in range(3):  # argmax at every pick
        picked[np.argmax(d.log_probs(d.core(picked[None]))[0])] = True
    assert np.array_equal(greedy, picked)
    beam = d.beam(35)
    keys = [configuration.format(c) for c in beam]
    assert len(set(keys)) == len(keys) == 35  # a beam as wide as the space lists all of it
    scores = [log_prob(d, c) for c in beam]
    assert all(a >= b - 1e-9 for a, b in zip(scores, scores[1:]))
    assert math.isclose(sum(math.exp(s) for s in scores), 1.0, rel_tol=1e-6)  # the whole distribution


def fake_problem(cap, calls):
    def velocities(active):
        calls.extend(configuration.format(r) for r in active)
        return active @ np.arange(1.0, 9.0)  # a deterministic stand-in: later segments are faster

    constraint = PROBLEM.constraint()
    return SearchProblem(constraint, velocities, cap, cycles_per_evaluation=2)


@pytest.mark.parametrize("cap, beam, stop", [(12, 4, "max_evaluations"), (35, 40, "complete")])
def test_greedy_first_never_a_repeat_never_past_the_cap(policy_zip, cap, beam, stop):
    calls: list[str] = []
    searched = fake_problem(cap, calls)
    d = designer(policy_zip)
    with pytest.raises(StopSearch) as done:
        conf = MethodConf(
            name="policy", max_evaluations=cap, design=PolicyConf(beam=beam, patience=5000, local_search=False)
        )
        policy_search.run(d, searched, conf, 0)
    assert done.value.reason == stop and searched.evaluations == len(calls) == len(set(calls)) == cap
    greedy = configuration.format(d.beam(1)[0])
    assert calls[0] == greedy == searched.notes["greedy_config"]
    assert 1 + searched.notes["from_beam"] + searched.notes["sampled"] == cap
    from_beam = [k for k in map(configuration.format, d.beam(beam)) if k != greedy]
    assert (
        searched.notes["from_beam"] == min(len(from_beam), cap - 1)
        and calls[1 : 1 + len(from_beam)] == (from_beam[: cap - 1])
    )  # the beam's configurations next, most probable first
    assert searched.rows[-1].cycles == 2 * cap
    if stop == "complete":
        assert searched.best_config == ".....XXX"  # the stand-in's fastest


def test_the_search_command_writes_the_greedy_choice_first(tmp_path, policy_zip):
    run_dir = tmp_path / "run"
    args = ["search", "method=policy", f"method.policy={policy_zip}", "method.max_evaluations=5", *CLI_PROBLEM]
    out = CliRunner().invoke(app, [*args, f"hydra.run.dir={run_dir}"])
    assert out.exit_code == 0, out.output
    record = json.loads((run_dir / "result.json").read_text())
    rows = (run_dir / "anytime.csv").read_text().splitlines()
    assert record["method"] == "policy" and record["evaluations"] == 5 and len(rows) == 1 + 5
    assert record["greedy_config"] == configuration.format(designer(policy_zip).beam(1)[0]) == rows[1].split(",")[4]
    assert record["oracle_config"] is not None and record["policy"] == str(policy_zip)


@pytest.fixture(scope="module")
def mlp_zip(tmp_path_factory):
    from wormopt.env.placement import PlacementEnv

    env = PlacementEnv(budget=3, n_segments=8, sim={"warmup_cycles": 1, "measure_cycles": 1})
    path = tmp_path_factory.mktemp("mlp") / "model.zip"
    TwoRateMaskablePPO("MlpPolicy", env, n_steps=8, batch_size=8, device="cpu").save(path)
    return path


@pytest.mark.parametrize(
    "extra, words",
    [
        (["method.policy=/nonexistent/run"], "method.policy=/nonexistent/run: not a finished pretraining run"),
        (["method.policy=TRAIN_RUN"], "not a finished pretraining run (wormopt pretrain, status done)"),
        (["method.policy=MLP_ZIP"], "(wormopt train) reads one problem's observation, not a problem's segments"),
        (["budget=null"], "method=policy picks exactly k segments: set budget=k"),
        (["gait.phase=rank"], "the policy reads each segment's phase as j dphi (gait.phase=index)"),
        (["method.design.beam=0"], "method.design.beam=0 is invalid: must be >= 1"),
        (["method.design.swap_batch=0"], "method.design.swap_batch=0 is invalid: must be >= 1"),
        (["method.design.swap_order=sideways"], "'sideways' is unknown: choose one of all, policy, adjacent"),
        (["method.design.pattern=maybe"], "method.design.pattern=maybe (Value 'maybe' is not a valid bool"),
    ],
)
def test_bad_policy_input_is_one_line_exit_2_and_no_run_dir(tmp_path, monkeypatch, mlp_zip, extra, words):
    train_run = tmp_path / "train_run"
    train_run.mkdir()
    (train_run / "result.json").write_text(json.dumps({"command": "train", "status": "done", "run_dir": "x"}))
    extra = [e.replace("TRAIN_RUN", str(train_run)).replace("MLP_ZIP", str(mlp_zip)) for e in extra]
    monkeypatch.chdir(tmp_path)
    out = CliRunner().invoke(app, ["search", "method=policy", *CLI_PROBLEM, *extra], prog_name="wormopt")
    assert out.exit_code == 2 and words in out.stderr and len(out.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "runs").exists()


def test_the_shipped_policy_loads_and_designs_n_11_budget_5(tmp_path):
    policy = policy_search.load_policy(policy_search.SHIPPED)
    assert policy.features_extractor.convs[0].in_channels == N_FEATURES
    run_dir = tmp_path / "shipped"
    args = ["search", "method=policy", "budget=5", "method.max_evaluations=10", *SHORT, f"hydra.run.dir={run_dir}"]
    out = CliRunner().invoke(app, args)
    assert out.exit_code == 0, out.output
    record = json.loads((run_dir / "result.json").read_text())
    assert record["evaluations"] == 10 and record["config"].count("X") == 5 and len(record["config"]) == 11
    assert record["policy"] == str(policy_search.SHIPPED) and record["stop"] == "max_evaluations"


# a problem of 220 configurations with a stand-in's velocities: the swap descent with the shipped policy, the
# fine-tune with the untrained one (the shipped policy is so sure here that 32 samples are 3 configurations)
WIDE = DesignProblem(12, 3, (), 1.0, 1.335, 0.3, 0.4, 5.0)


def shipped_designer(path=policy_search.SHIPPED):
    return policy_search.Designer(policy_search.load_policy(path), WIDE, BASE)


def wide_problem(cap, calls):
    weights = np.sin(np.arange(1.0, 13.0) * 1.7)  # a stand-in with its optimum away from the policy's favourites

    def velocities(active):
        calls.extend(configuration.format(r) for r in active)
        return active @ weights

    return SearchProblem(WIDE.constraint(), velocities, cap, cycles_per_evaluation=2)


def state(policy):
    return {k: v.clone() for k, v in policy.state_dict().items()}


def test_a_step_moves_the_copy_toward_the_better_sample_and_leaves_the_cached_policy_alone(policy_zip):
    d = shipped_designer(policy_zip)
    before = state(d.policy)
    tune = policy_search.FineTune(d, lr=1e-3)
    rows = d.sample(6, np.random.default_rng(0))
    lp = tune.log_prob(rows)
    # with gradients, the same numbers as sampling's log-probabilities (picks in increasing order)
    want = [sum(d.log_probs(d.core(np.isin(np.arange(12), np.flatnonzero(r)[:t])[None]))[0, j]
                for t, j in enumerate(np.flatnonzero(r))) for r in rows]  # fmt: skip
    assert lp.requires_grad and np.allclose(lp.detach().numpy(), want, atol=1e-5)
    good, bad = rows[0], next(r for r in rows if not (r == rows[0]).all())
    pair = np.array([good, bad])
    gap = float(tune.log_prob(pair).detach().diff()[0])  # log pi(bad) - log pi(good)
    tune.step(pair, np.array([2.0, 1.0]))
    assert tune.steps == 1 and float(tune.log_prob(pair).detach().diff()[0]) < gap  # the better one gained on the worse
    changed = [k for k, v in tune.designer.policy.state_dict().items() if not th.equal(v, before[k])]
    assert "action_net.score.weight" in changed and "features_extractor.convs.0.weight" in changed
    assert all(th.equal(v, before[k]) for k, v in d.policy.state_dict().items())  # the cached one: untouched
    assert policy_search.load_policy(policy_zip) is d.policy
    tune.step(pair, np.array([1.5, 1.5]))  # equal scores teach nothing: no step
    assert tune.steps == 1


def run_wide(path, cap, after, seed=0, lr=1e-2):
    calls: list[str] = []
    searched = wide_problem(cap, calls)
    conf = MethodConf(
        name="policy",
        max_evaluations=cap,
        # no swap descent: the samples (and the fine-tune) follow the beam directly
        design=PolicyConf(beam=4, patience=5000, finetune_after=after, lr=lr, local_search=False),
    )
    with pytest.raises(StopSearch) as done:
        policy_search.run(shipped_designer(path), searched, conf, seed)
    assert done.value.reason == "max_evaluations"
    return searched, calls


@pytest.mark.parametrize("after", [0, 13])
def test_the_fine_tune_starts_after_finetune_after_evaluations_and_the_cap_holds(after, policy_zip):
    cached = state(policy_search.load_policy(policy_zip))
    plain, plain_calls = run_wide(policy_zip, 40, -1)
    tuned, calls = run_wide(policy_zip, 40, after)
    assert plain.notes["finetune_steps"] == plain.notes["sampled_finetuned"] == 0
    for s, c in ((plain, plain_calls), (tuned, calls)):  # the cap, exactly, each configuration once
        assert s.evaluations == len(c) == len(set(c)) == 40 and 1 + s.notes["from_beam"] + s.notes["sampled"] == 40
    notes = tuned.notes
    assert notes["from_beam"] == 3 and 0 < notes["sampled_finetuned"] < notes["sampled"]
    assert notes["finetune_steps"] >= 1
    untuned = 40 - notes["sampled_finetuned"]  # evaluations before the first sample from a tuned copy
    assert untuned >= max(after, 4) and calls[:untuned] == plain_calls[:untuned]  # until then the same run
    assert calls != plain_calls  # and then another
    if after == 13:  # the first batch sampled once 13 were spent is the last sampled by the pretrained policy
        assert untuned - 13 <= policy_search.BATCH and calls[:13] == plain_calls[:13]
    assert all(th.equal(v, cached[k]) for k, v in policy_search.load_policy(policy_zip).state_dict().items())


@pytest.mark.parametrize("order, pattern", [("all", False), ("policy", False), ("policy", True), ("adjacent", True)])
def test_the_local_search_after_the_beam_swaps_its_way_to_the_optimum_of_a_linear_stand_in(order, pattern):
    """On velocities linear in the segments every swap-local optimum is the optimum (the 3 largest weights): the
    descent from the beam's best reaches it, by swaps only, before any sample is drawn, in every order, with or
    without the pattern move."""
    calls: list[str] = []
    searched = wide_problem(220, calls)
    design = PolicyConf(
        beam=4, patience=20, finetune_after=-1, local_search=True, swap_order=SwapOrder(order), pattern=pattern
    )
    try:
        policy_search.run(
            shipped_designer(), searched, MethodConf(name="policy", max_evaluations=220, design=design), 0
        )
    except StopSearch:
        pass
    weights = np.sin(np.arange(1.0, 13.0) * 1.7)
    optimum = configuration.format(np.isin(np.arange(12), np.argsort(weights)[-3:]))
    notes = searched.notes
    descent = calls[1 + notes["from_beam"] : 1 + notes["from_beam"] + notes["from_local_search"]]
    assert notes["from_local_search"] > 0 and optimum in descent and searched.best_config == optimum
    assert all(c.count("X") == 3 for c in descent) and len(set(calls)) == len(calls) == searched.evaluations


def test_the_same_seed_gives_the_same_fine_tuned_run_and_another_seed_another(policy_zip):
    runs = [run_wide(policy_zip, 40, 0, seed) for seed in (3, 3, 4)]
    (a, calls_a), (b, calls_b), (c, calls_c) = runs
    assert calls_a == calls_b and a.notes == b.notes and a.best_score == b.best_score
    assert [r.best_score for r in a.rows] == [r.best_score for r in b.rows]
    assert calls_c != calls_a and c.notes["finetune_steps"] >= 1  # another seed: other samples, another copy


def test_the_search_command_fine_tunes_the_same_per_seed(tmp_path, monkeypatch, policy_zip):
    monkeypatch.chdir(tmp_path)
    problem = [*SHORT, "dynamics.n_segments=10", "budget=3", "method.max_evaluations=30", "method.design.beam=4"]
    problem += [f"method.policy={policy_zip}"]  # the untrained policy: its samples differ (the shipped one's repeat)
    problem += ["method.design.local_search=false"]  # the samples follow the beam: the fine-tune has evaluations

    def record(seed, name):
        run_dir = tmp_path / name
        args = [
            "search",
            "method=policy",
            *problem,
            "method.design.finetune_after=0",
            "method.design.lr=0.01",
            f"seed={seed}",
        ]
        out = CliRunner().invoke(app, [*args, f"hydra.run.dir={run_dir}"])
        assert out.exit_code == 0, out.output
        result = json.loads((run_dir / "result.json").read_text())
        return result, [line.split(",")[4] for line in (run_dir / "anytime.csv").read_text().splitlines()[1:]]

    (a, rows_a), (b, rows_b), (c, rows_c) = record(5, "a"), record(5, "b"), record(6, "c")
    numbers = ("config", "velocity_mps", "evaluations", "cycles", "finetune_steps", "sampled_finetuned", "sampled")
    assert all(a[k] == b[k] for k in numbers) and rows_a == rows_b
    assert a["finetune_steps"] >= 1 and a["sampled_finetuned"] > 0 and a["evaluations"] == 30
    assert rows_c != rows_a and c["evaluations"] == 30  # another seed, another path


@pytest.mark.parametrize(
    "extra, words",
    [
        (["method.design.finetune_after=-2"], "method.design.finetune_after=-2 is invalid: must be >= 0, or -1"),
        (["method.design.lr=0"], "method.design.lr=0.0 is invalid: must be finite and > 0"),
        (["method.design.lr=nan"], "method.design.lr=nan is invalid: must be finite and > 0"),
        (["method.design.reheat=0.5"], "method.design.reheat=0.5 is invalid: must be finite and >= 1 (1: never)"),
        (["method.design.reheat=inf"], "method.design.reheat=inf is invalid: must be finite and >= 1 (1: never)"),
    ],
)
def test_bad_fine_tune_settings_are_one_line_exit_2_and_no_run_dir(tmp_path, monkeypatch, extra, words):
    monkeypatch.chdir(tmp_path)
    out = CliRunner().invoke(app, ["search", "method=policy", *CLI_PROBLEM, *extra], prog_name="wormopt")
    assert out.exit_code == 2 and words in out.stderr and len(out.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "runs").exists()


def test_the_preset_holds_the_fine_tune_defaults():
    from dataclasses import asdict

    from omegaconf import OmegaConf

    from wormopt.config.compose import compose

    preset = OmegaConf.to_container(compose(["method=policy"]).method.design)
    want = {"beam": 8, "patience": 200, "finetune_after": 0, "lr": 0.01, "local_search": True}
    want |= {"swap_order": SwapOrder.adjacent, "swap_batch": 8, "pattern": True, "reheat": 1.0}
    assert preset == asdict(PolicyConf()) == want


@pytest.mark.parametrize("batch", [8, 3])
def test_the_ordered_descent_tries_the_most_probable_swaps_first_and_moves_on_the_first_better_batch(batch):
    """swap_order=policy: the first batch after the beam is the ``swap_batch`` unevaluated swaps of the beam's best
    with the highest log pi, most probable first; the next batch is drawn around the best of the first batch that
    beat it."""
    calls: list[str] = []
    searched = wide_problem(220, calls)
    design = PolicyConf(
        beam=4,
        patience=20,
        finetune_after=-1,
        local_search=True,
        swap_order=SwapOrder.policy,
        swap_batch=batch,
        pattern=False,  # the next batch straight after the first that improves
    )
    d = shipped_designer()
    try:
        policy_search.run(d, searched, MethodConf(name="policy", max_evaluations=220, design=design), 0)
    except StopSearch:
        pass
    beam = calls[: 1 + searched.notes["from_beam"]]
    weights = np.sin(np.arange(1.0, 13.0) * 1.7)
    score = {c: float(configuration.parse(c, 12) @ weights) for c in calls}
    start = max(beam, key=score.get)
    around_start = neighbours(configuration.parse(start, 12), WIDE.constraint())
    swaps = [r for r in around_start if configuration.format(r) not in beam]
    lp = d.log_prob(np.array(swaps)).numpy()
    want = [configuration.format(swaps[i]) for i in np.argsort(-lp, kind="stable")[:batch]]
    first = calls[len(beam) : len(beam) + batch]
    assert first == want and np.all(np.diff(np.sort(lp)[::-1][:batch]) <= 0)
    better = [c for c in first if score[c] > score[start]]
    assert better  # on this stand-in the most probable swaps include an improvement
    moved = max(better, key=score.get)
    second = calls[len(beam) + batch : len(beam) + 2 * batch]
    around = {configuration.format(r) for r in neighbours(configuration.parse(moved, 12), WIDE.constraint())}
    assert second and set(second) <= around


def reheated_run(reheat: float) -> tuple[str, list[str], SearchProblem]:
    """The shipped policy on WIDE, samples straight after a beam of 4, no fine-tune: (stop, calls, problem)."""
    calls: list[str] = []
    searched = wide_problem(120, calls)
    design = PolicyConf(beam=4, patience=40, finetune_after=-1, local_search=False, reheat=reheat)
    try:
        policy_search.run(shipped_designer(), searched, MethodConf("policy", max_evaluations=120, design=design), 0)
        return "converged", calls, searched
    except StopSearch as stop:
        return stop.reason, calls, searched


def test_reheat_spreads_a_sure_policys_samples_over_the_cap_where_without_it_they_repeat_until_patience():
    """The shipped policy on WIDE is sure: without reheat its samples repeat and patience ends the run short of the
    cap; with reheat 2 every batch that brings nothing new flattens them, and the run spends the cap, each
    configuration once. Both runs begin with the same greedy choice and beam (reheat changes only the samples)."""
    stop, plain, searched = reheated_run(1.0)
    assert stop == "converged" and searched.evaluations < 40
    start = 1 + searched.notes["from_beam"]
    stop, calls, searched = reheated_run(2.0)
    assert stop == "max_evaluations" and searched.evaluations == len(calls) == len(set(calls)) == 120
    assert calls[:start] == plain[:start] and start == 1 + searched.notes["from_beam"]


def converged_run(cap: int) -> tuple[str, list[str], SearchProblem]:
    """The shipped policy on PROBLEM (35 configurations): a beam of 2, then samples until 8 repeats in a row."""
    calls: list[str] = []
    searched = fake_problem(cap, calls)
    design = PolicyConf(beam=2, patience=8, finetune_after=-1, local_search=False)
    try:
        policy_search.run(
            designer(policy_search.SHIPPED), searched, MethodConf("policy", max_evaluations=cap, design=design), 0
        )
        return "converged", calls, searched
    except StopSearch as stop:
        return stop.reason, calls, searched


def test_converged_samples_are_followed_by_the_configurations_left_most_probable_first_only_if_they_fit_the_cap():
    """Once the samples repeat, the configurations not yet evaluated are evaluated in order of the policy's
    probability and the run ends complete at the stand-in's optimum; with one evaluation too few left for them it
    ends converged at the same point, none of them evaluated."""
    stop, calls, searched = converged_run(100)
    n = searched.notes["enumerated"]
    assert stop == "complete" and searched.evaluations == len(calls) == len(set(calls)) == 35
    assert 0 < n < 35 and 1 + searched.notes["from_beam"] + searched.notes["sampled"] + n == 35
    assert searched.best_config == ".....XXX"
    tail = np.array([configuration.parse(k, 8) for k in calls[-n:]])
    lp = designer(policy_search.SHIPPED).log_prob(tail).numpy()
    assert np.all(np.diff(lp) <= 1e-6)  # most probable first
    stop, short, searched = converged_run(34)
    assert stop == "converged" and short == calls[: 35 - n] and searched.notes["enumerated"] == 0


def rows_of(*texts: str) -> np.ndarray:
    return np.array([configuration.parse(t, len(texts[0])) for t in texts])


def test_adjacent_swaps_are_the_moves_of_a_runs_end_next_to_a_run_and_no_other():
    current = configuration.parse("XXX....XXXX...", 14)
    moves = {
        "XXX.....XXXX..": True,  # the long run shifted right by one
        "XXX...XXXX....": True,  # shifted left by one
        "XXXX....XXX...": True,  # a segment from the long run's head to the short run's tail
        "XX....XXXXX...": True,  # from the short run's tail to the long run's head
        "XXX....X.XX..X": False,  # a segment out of the long run's middle
        "XXX....XXX...X": False,  # its tail to a segment next to no run
    }
    got = policy_search.adjacent_swaps(current, rows_of(*moves))
    assert got.tolist() == list(moves.values())


@pytest.mark.parametrize(
    "before, after, masked, repeat",
    [
        ("XX...XXXX.....", "XX....XXXX....", (), "XX.....XXXX..."),  # a run shifted right: shifted again
        ("XX...XXXX.....", "XXX...XXX.....", (), "XXXX...XX....."),  # the head run grew from the long one: again
        ("..X.....", "...X....", (), "....X..."),  # a lone segment moved right: moved on
        ("..XXX...", ".XXX....", (), "XXX....."),  # shifted left
        (".XXX....", "XXX.....", (), None),  # at the head: no segment further
        ("XX...XXXX.....", "XX....XXXX....", (10,), None),  # the next segment is masked
    ],
)
def test_the_pattern_move_repeats_the_last_swap_a_segment_further_or_is_none_where_it_cannot(
    before, after, masked, repeat
):
    free = ~np.isin(np.arange(len(before)), masked)
    b, a = (configuration.parse(t, len(before)) for t in (before, after))
    got = policy_search.pattern_move(b, a, free)
    assert (None if got is None else configuration.format(got)) == repeat


def test_the_descent_with_adjacent_swaps_first_and_pattern_moves_shifts_a_block_one_evaluation_a_step():
    """A stand-in that wants one block centred on segment 8: from XXX......... the first batch holds both
    adjacent swaps first and takes the shift; then each shift is repeated alone, one evaluation each, until the
    block is centred and the next shift is worse; then the batches resume."""
    calls: list[str] = []

    def velocities(active):
        calls.extend(configuration.format(r) for r in active)
        runs = np.count_nonzero(np.diff(np.pad(active, ((0, 0), (1, 0))).astype(int), axis=1) == 1, axis=1)
        centroid = (active * np.arange(12)).sum(axis=1) / 3
        return 10 - (centroid - 8) ** 2 - 100 * (runs - 1)

    searched = SearchProblem(WIDE.constraint(), velocities, 200, cycles_per_evaluation=2)
    start = configuration.parse("XXX.........", 12)
    searched.evaluate(start[None])
    policy_search.ordered_descent(shipped_designer(), searched, start, 8, adjacent_first=True, pattern=True)
    assert set(calls[1:3]) == {".XXX........", "XX.X........"} and len(calls) > 9  # the adjacent swaps first
    shifts = ["." * s + "XXX" + "." * (9 - s) for s in range(2, 9)]  # [2, 3, 4] ... [8, 9, 10], the last worse
    assert calls[9:16] == shifts and searched.best_config == shifts[-2]
