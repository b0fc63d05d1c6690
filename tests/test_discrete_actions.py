"""Multi-discrete actions through the ROS service's plain logic (issue 13, SUMO: the next green phase of 4
junctions): the one validation rule (f2c_core.actions.ActionEncoding.check), the simulator refusing and counting
bad phases (sim_bridges.gym_sim on the real SUMO grid), the action message with the scenario's names (adapters,
CdrTemplate), the belief core feeding the model the one-hots of the received phases, and LatentPolicy acting with
integer phases. No ROS graph; libsumo runs one simulation per process, so every simulator here is closed."""
from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
import torch

from f2c_core.actions import ActionEncoding, InvalidAction
from f2c_core.config_files import config_path
from f2c_core.fast_step import NumpyBeliefFilter
from f2c_core.mvssm import MVSSM, ModelConfig
from f2c_ros.belief_core import BeliefCore
from f2c_ros.latent_policy import LatentPolicy, PolicyError
from f2c_ros.scenario import ScenarioError, load_scenario
from f2c_ros.wire import adapters
from f2c_ros.wire.contract import ActionCodec

SUMO = load_scenario(config_path("sumo_ros.yaml"))
BIPEDAL = load_scenario(config_path("bipedal_ros.yaml"))
NVEC = (4, 4, 4, 4)
TICK_NS = 5_000_000_000          # 0.2 Hz: one SUMO step = 5 simulated seconds

BAD = [([0, 1, 2], "wrong_length"), ([0, 1, 2, math.nan], "non_finite"), ([0, 1.5, 2, 3], "not_integer"),
       ([0, 1, 2, 1 + 1e-12], "not_integer"), ([0, 4, 2, 3], "out_of_range"), ([-1, 0, 0, 0], "out_of_range"),
       (["a", "b", "c", "d"], "malformed")]


# ---------------------------------------------------------------------------------------------- the rule
@pytest.mark.parametrize("action, reason", BAD)
def test_a_multi_discrete_action_must_be_integers_in_range(action, reason):
    enc = SUMO.action.encoding()
    with pytest.raises(InvalidAction) as err:
        enc.check(np.asarray(action, dtype=object if reason == "malformed" else np.float64))
    assert err.value.reason == reason


def test_checked_phases_are_ints_and_encode_as_one_hots():
    enc = SUMO.action.encoding()
    a = enc.check(np.array([3.0, 0.0, 1.0, 2.0]))
    assert a.dtype == np.int64 and a.tolist() == [3, 0, 1, 2]
    np.testing.assert_array_equal(enc.encode(a), np.eye(4, dtype=np.float32)[[3, 0, 1, 2]].reshape(-1))
    box = BIPEDAL.action.encoding(1.0)                     # a continuous action: floats, clipped only by encode
    np.testing.assert_array_equal(box.check([2.0, -3.0, 0.5, 1.0]), [2.0, -3.0, 0.5, 1.0])
    np.testing.assert_array_equal(box.encode([2.0, -3.0, 0.5, 1.0]), [1.0, -1.0, 0.5, 1.0])


def test_the_scenario_action_block_is_checked(tmp_path):
    assert (SUMO.action.names, SUMO.action.nvec, SUMO.action.dim) == (("1", "2", "5", "6"), NVEC, 16)
    assert BIPEDAL.action.names == adapters.ACTION_NAMES and BIPEDAL.action.nvec is None
    src = config_path("sumo_ros.yaml").read_text()
    for bad, match in (('names: ["1", "2", "5"]', "needs 4"), ("names: [1, 2, 5, 6]", "list of strings"),
                       ('names: ["1", "1", "5", "6"]', "distinct")):
        path = tmp_path / "sumo_ros.yaml"
        path.write_text(src.replace('names: ["1", "2", "5", "6"]', bad).replace("views: sumo.yaml",
                                                                                 f"views: {config_path('sumo.yaml')}"))
        with pytest.raises(ScenarioError, match=match):
            load_scenario(path)


# ---------------------------------------------------------------------------------------------- the simulator
def test_the_simulator_refuses_and_counts_phases_that_are_no_actions():
    from sim_bridges.gym_sim import GymSim, SimDriver

    sim = GymSim(SUMO.sim.env_id, SUMO.tick_hz, seed=4, episodes=1, max_episode_steps=3, action_dim=16,
                 action_nvec=NVEC)
    try:
        d = SimDriver(sim, "lockstep", action_timeout_s=1.0)
        t0 = d.start(now=0.0)
        np.testing.assert_array_equal(d.last_action, [0, 0, 0, 0])     # held before any answer: phase 0
        for action, _ in BAD[:-1]:
            assert d.on_action(np.asarray(action, np.float64), t0.stamp_ns) == "rejected"
        assert d.rejected == {"wrong_length": 1, "non_finite": 1, "not_integer": 2, "out_of_range": 2}
        assert not d.due(0.1)                                # a refused action answers nothing
        assert d.on_action(np.array([1.0, 2.0, 3.0, 0.0]), t0.stamp_ns) == "accepted"
        t1, timed_out = d.advance(0.1)
        assert not timed_out and d.last_action.dtype == np.int64 and d.last_action.tolist() == [1, 2, 3, 0]
        assert (t1.tick, t1.stamp_ns) == (1, TICK_NS)        # tick t at t * 5 s, SUMO's own clock agrees
        assert t1.observation.shape == (84,) and 0 < t1.reward <= 1
        with pytest.raises(InvalidAction, match="out_of_range|must lie"):
            sim.step([0, 0, 0, 7])
    finally:
        sim.close()


def test_the_simulator_checks_its_action_space_and_its_clock():
    from sim_bridges.gym_sim import GymSim

    with pytest.raises(ValueError, match=r"MultiDiscrete\(\[4, 4, 4\]\)"):
        GymSim(SUMO.sim.env_id, SUMO.tick_hz, action_dim=12, action_nvec=(4, 4, 4))
    with pytest.raises(ValueError, match="Box of shape"):
        GymSim(SUMO.sim.env_id, SUMO.tick_hz, action_dim=4)
    sim = GymSim(SUMO.sim.env_id, 1.0, episodes=1, max_episode_steps=3, action_dim=16, action_nvec=NVEC)
    try:
        sim.start()
        with pytest.raises(RuntimeError, match="tick_hz 1 says 1 s"):   # a SUMO step is 5 s, not 1 s
            sim.step([0, 0, 0, 0])
    finally:
        sim.close()


# ---------------------------------------------------------------------------------------------- the wire
def test_phases_travel_exactly_with_the_junction_names():
    phases = np.array([3, 0, 2, 1])
    msg = adapters.action_to_msg(phases, 7 * TICK_NS, SUMO.action.names)
    assert list(msg.name) == ["1", "2", "5", "6"] and list(msg.effort) == [3.0, 0.0, 2.0, 1.0]
    got, stamp = adapters.action_from_msg(msg, SUMO.action.names, np.float64)
    assert stamp == 7 * TICK_NS and got.dtype == np.float64 and got.tolist() == [3.0, 0.0, 2.0, 1.0]
    msg.name = ["6", "5", "2", "1"]                          # names, when sent, reorder
    assert adapters.action_from_msg(msg, SUMO.action.names, np.float64)[0].tolist() == [1.0, 2.0, 0.0, 3.0]
    with pytest.raises(adapters.AdapterError) as err:         # Bipedal's joint names are not the junctions
        adapters.action_from_msg(msg, BIPEDAL.action.names)
    assert err.value.reason == "wrong_names"
    from rclpy.serialization import deserialize_message, serialize_message

    from f2c_ros.wire.cdr_padding import canonical_bytes

    tpl = ActionCodec(SUMO.action.names).template
    assert tpl is not None
    reused = adapters.ActionMessage(SUMO.action.names)
    for k, a in enumerate(([0, 1, 2, 3], [3, 3, 3, 3], np.array([1, 0, 0, 2], np.int64))):
        ref = adapters.action_to_msg(a, k * TICK_NS, SUMO.action.names)
        data = tpl.encode(a, k * TICK_NS)
        assert data == canonical_bytes(ref, bytes(serialize_message(ref)))
        assert deserialize_message(data, type(ref)) == ref == reused.fill(a, k * TICK_NS)


# ---------------------------------------------------------------------------------------------- the belief
@pytest.fixture(scope="module")
def sumo_model() -> MVSSM:
    torch.manual_seed(0)
    return MVSSM(SUMO.views, SUMO.action.dim, ModelConfig(latent_dim=12, hidden_dim=16)).eval()


def _core(model: MVSSM) -> BeliefCore:
    return BeliefCore(SUMO.views, NumpyBeliefFilter.from_model(model), SUMO.belief.window_s,
                      SUMO.belief.max_future_s, action_encoding=SUMO.action.encoding())


def test_the_belief_core_feeds_the_model_the_one_hots_of_the_received_phases(sumo_model):
    core, ref = _core(sumo_model), NumpyBeliefFilter.from_model(sumo_model)
    enc = ActionEncoding(nvec=NVEC)
    rng = np.random.default_rng(0)
    prev = enc.zeros()
    for k in range(6):
        t = k * TICK_NS
        sent = {v.name: rng.uniform(0, 1, v.size).astype(np.float32) for v in SUMO.views}
        mask = np.array([True, k % 2 == 0, True, k != 3])      # junction_2 every other tick, junction_6 once gone
        for present, (name, x) in zip(mask, sent.items()):
            if present:
                assert core.on_view(name, x, t, 0, t) is None
        mean, var, got_mask = core.tick(t)
        want_mean, want_logvar = ref.step(prev, *ref.pack({n: (x if m else None) for m, (n, x) in
                                                           zip(mask, sent.items())}))
        np.testing.assert_array_equal(got_mask, mask)
        np.testing.assert_array_equal(mean, want_mean)
        np.testing.assert_array_equal(var, np.exp(want_logvar.astype(np.float64)))
        phases = rng.integers(0, 4, 4)
        assert core.on_action(phases.astype(np.float64), t) is None          # as the wire carries them: floats
        prev = enc.encode(phases)
        np.testing.assert_array_equal(core.prev_action, prev)
        assert core.prev_action.shape == (16,) and core.prev_action.sum() == 4


@pytest.mark.parametrize("action, reason", BAD)
def test_the_belief_core_rejects_phases_that_are_no_actions(sumo_model, action, reason):
    core = _core(sumo_model)
    assert core.on_action([0.0, 1.0, 2.0, 3.0], 0) is None
    assert core.on_action(np.asarray(action, dtype=object if reason == "malformed" else np.float64),
                          TICK_NS) == reason
    assert core.action_rejected == {reason: 1}
    np.testing.assert_array_equal(core.prev_action, ActionEncoding(nvec=NVEC).encode([0, 1, 2, 3]))


def test_the_encoding_must_fit_the_model(sumo_model):
    with pytest.raises(ValueError, match="16"):
        BeliefCore(SUMO.views, NumpyBeliefFilter.from_model(sumo_model), 1.0, 0.005,
                   action_encoding=ActionEncoding(nvec=(4, 4)))


# ---------------------------------------------------------------------------------------------- the policy
def _ppo(action_space: gym.Space, latent: int = 12):
    from stable_baselines3 import PPO

    class Latent(gym.Env):
        observation_space = gym.spaces.Box(-np.inf, np.inf, (latent,), np.float32)

        def __init__(self):
            self.action_space = action_space

        def reset(self, seed=None, options=None):
            return np.zeros(latent, np.float32), {}

        def step(self, a):
            return np.zeros(latent, np.float32), 0.0, True, False, {}

    return PPO("MlpPolicy", Latent(), n_steps=64, batch_size=64, seed=1)


def test_latent_policy_acts_with_integer_phases_as_ppo_predicts():
    ppo = _ppo(gym.spaces.MultiDiscrete(list(NVEC)))
    policy = LatentPolicy(ppo)
    assert (policy.nvec, policy.action_dim) == (NVEC, 4)
    policy.check_action(SUMO.action.names, SUMO.action.nvec)
    rng = np.random.default_rng(1)
    for _ in range(20):
        mean = rng.normal(0, 3, 12).astype(np.float32)
        a = policy.act(mean, np.ones(12))
        want, _ = ppo.predict(mean, deterministic=True)
        assert a.dtype == np.int64 and a.tolist() == np.asarray(want).tolist()
        assert ((0 <= a) & (a < 4)).all()
    with pytest.raises(PolicyError, match=r"acts in MultiDiscrete\(\[4 4 4 4\]\), the scenario's action is Box"):
        policy.check_action(BIPEDAL.action.names, BIPEDAL.action.nvec)
    box = LatentPolicy(_ppo(gym.spaces.Box(-1, 1, (4,), np.float32)))
    with pytest.raises(PolicyError, match="scenario's action is MultiDiscrete"):
        box.check_action(SUMO.action.names, SUMO.action.nvec)
    with pytest.raises(PolicyError, match="neither a Box nor a MultiDiscrete"):
        LatentPolicy(_ppo(gym.spaces.Discrete(3)))
