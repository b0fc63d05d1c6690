"""The SUMO 2x2 grid env (sim_bridges.sumo.env): each junction's 21 numbers rebuilt from libsumo's own queries,
the paper's reward (finite when nothing waits), reproducible seeds, and the multi-view stacks of
config/sumo.yaml (raw, Vanilla-RL, belief with one-hot actions) passing the env checkers. libsumo runs one
simulation per process: every test closes its env."""
import gymnasium as gym
import numpy as np
import pytest
import torch

from f2c_core.actions import ActionEncoding
from f2c_core.config_files import config_path
from f2c_core.mvssm import MVSSM, ModelConfig
from sim_bridges.multiview import load_scenario, make_multiview_env
from sim_bridges.sumo.env import ENV_ID, JUNCTIONS, WAIT_FLOOR_S, grid_reward, net_files

SUMO_YAML = config_path("sumo.yaml")


@pytest.fixture
def env():
    e = gym.make(ENV_ID)
    try:
        yield e
    finally:
        e.close()


def green_states(j: str) -> list[str]:
    """The net's green phases of junction j (its static program, read from the net file, not the running sim)."""
    import sumolib

    net = sumolib.net.readNet(str(net_files()[0]), withPrograms=True)
    phases = net.getTLS(j).getPrograms()["0"].getPhases()
    return [p.state for p in phases if "y" not in p.state]


def expected_view(j: str, duration_s: float) -> np.ndarray:
    import libsumo

    lanes = list(dict.fromkeys(libsumo.trafficlight.getControlledLanes(j)))
    assert len(lanes) == 8
    state = libsumo.trafficlight.getRedYellowGreenState(j)
    greens = green_states(j)
    assert "y" not in state and state in greens, state   # 5 s steps, 2 s yellow: green at every observation
    onehot = np.eye(4, dtype=np.float32)[greens.index(state)]
    cap = [libsumo.lane.getLength(lane) / (2.5 + libsumo.lane.getLastStepLength(lane)) for lane in lanes]
    dens = [min(1.0, libsumo.lane.getLastStepVehicleNumber(lane) / c) for lane, c in zip(lanes, cap)]
    queue = [min(1.0, libsumo.lane.getLastStepHaltingNumber(lane) / c) for lane, c in zip(lanes, cap)]
    return np.concatenate([onehot, [min(1.0, duration_s / 50.0)], dens, queue]).astype(np.float32)


def expected_reward() -> float:
    import libsumo

    waits = []
    for j in JUNCTIONS:
        lanes = list(dict.fromkeys(libsumo.trafficlight.getControlledLanes(j)))
        waits.append(sum(libsumo.vehicle.getAccumulatedWaitingTime(v)
                         for lane in lanes for v in libsumo.lane.getLastStepVehicleIDs(lane)))
    return min(1.0 / max(w, 1.0) for w in waits), waits


def test_each_junction_view_is_sumos_state(env):
    """The 21 numbers per junction (phase one-hot, phase duration, densities, stopped densities) and the reward,
    rebuilt from libsumo at every step of a 400 s run with phase changes."""
    import libsumo

    obs, _ = env.reset(seed=11)
    rng = np.random.default_rng(0)
    changed_at = dict.fromkeys(JUNCTIONS, 0.0)
    last_state = {j: libsumo.trafficlight.getRedYellowGreenState(j) for j in JUNCTIONS}
    saw_wait = saw_change = False
    for step in range(80):
        now = libsumo.simulation.getTime()
        for i, j in enumerate(JUNCTIONS):
            np.testing.assert_allclose(obs[21 * i:21 * (i + 1)], expected_view(j, now - changed_at[j]), atol=1e-6,
                                       err_msg=f"junction {j} at {now} s")
        action = rng.integers(0, 4, 4) if step % 3 == 0 else np.argmax(obs.reshape(4, 21)[:, :4], 1)
        obs, r, term, trunc, info = env.step(action)
        assert not term and not trunc and info["sim_time"] == now + 5
        for j in JUNCTIONS:   # a switch starts at the action time: 2 s yellow, then the new green
            s = libsumo.trafficlight.getRedYellowGreenState(j)
            if s != last_state[j]:
                changed_at[j], last_state[j], saw_change = now, s, True
        want, waits = expected_reward()
        assert r == pytest.approx(want, rel=1e-9) and 0 < r <= 1
        saw_wait |= max(waits) > WAIT_FLOOR_S
    assert saw_change and saw_wait


def test_reward_is_finite_when_no_vehicle_waits(env):
    assert grid_reward([0.0, 0.0, 0.0, 0.0]) == 1.0          # 1 / max(0, 1 s): the largest reward
    assert grid_reward([0.0, 4.0, 0.5, 2.0]) == 0.25          # the worst junction counts
    env.reset(seed=0)
    _, r, *_ = env.step(np.zeros(4, np.int64))                # 5 s in: hardly any vehicle, none waiting long
    assert np.isfinite(r) and 0 < r <= 1


def test_same_seed_same_episode_and_truncation_at_720_steps():
    e = gym.make(ENV_ID, num_seconds=300)
    try:
        runs = []
        for _ in range(2):
            obs, info = e.reset(seed=5)
            assert info["sumo_seed"] == 5
            traj, done, n = [obs], False, 0
            while not done:
                obs, r, term, trunc, _ = e.step(np.array([n % 4, 0, 1, (n // 3) % 4]))
                traj.append(np.append(obs, r))
                n += 1
                done = term or trunc
            runs.append((n, np.concatenate(traj)))
        assert runs[0][0] == 60 and trunc and not term          # 300 s / 5 s, truncated, never terminated
        np.testing.assert_array_equal(runs[0][1], runs[1][1])
        e.reset(seed=6)
        other = e.step(np.zeros(4, np.int64))
        assert e.unwrapped.sumo_seed == 6 and other is not None
    finally:
        e.close()
    scen = load_scenario(SUMO_YAML)
    assert scen.max_episode_steps == 720 and gym.spec(ENV_ID).kwargs == {}   # 3600 s by default


def test_multiview_stacks_pass_the_env_checkers(tmp_path):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    from f2c_core.checkpoint import save_checkpoint

    scen = load_scenario(SUMO_YAML)
    assert [v.name for v in scen.views] == [f"junction_{j}" for j in JUNCTIONS] and scen.action_dim == 16
    torch.manual_seed(0)
    save_checkpoint(tmp_path / "f2c.pt", MVSSM(scen.views, scen.action_dim, ModelConfig(latent_dim=84)), "f2c", {})
    for rep in ("raw", "vanilla", tmp_path / "f2c.pt"):
        env = make_multiview_env(SUMO_YAML, "random_k:2", seed=3, representation=rep, max_episode_steps=20)
        try:
            check_env(env.unwrapped)
            check_env(env, skip_render_check=True)
            sb3_check_env(env, warn=False)
            obs, info = env.reset(seed=3)
            assert info["view_mask"].sum() == 2
            if rep != "raw":
                assert obs.shape == (84,)
        finally:
            env.close()


def test_one_hot_action_encoding():
    enc = ActionEncoding.from_space(gym.spaces.MultiDiscrete([4, 4, 4, 4]))
    assert enc.dim == 16
    e = enc.encode([3, 0, 1, 2])
    assert e.tolist() == [0, 0, 0, 1, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0]
    assert enc.decode(e).tolist() == [3, 0, 1, 2]
    with pytest.raises(ValueError, match="integers"):
        enc.encode([4, 0, 0, 0])
    box = ActionEncoding.from_space(gym.spaces.Box(-1, 1, (4,)))
    assert box.encode([2.0, -3.0, 0.5, 0.0]).tolist() == [1.0, -1.0, 0.5, 0.0]   # clipped as applied
