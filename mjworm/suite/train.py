"""A learned policy for a suite task (Stable-Baselines3), compared with the paper's controller.

:func:`train` runs PPO on the vector environment (:class:`mjworm.suite.gym.WormVectorEnv`,
many worms in one compiled batch, on the ODE engine by default) with observation and reward
normalisation, until a wall-clock budget or a number of steps is spent; it keeps the model,
the normalisation statistics and the learning curve, saved as it goes. :func:`evaluate` then
runs the trained policy (deterministic) and the paper's :class:`TransitionPolicy` on the
MuJoCo environment over the same seeds (the same random starts) and reports the mean return,
the distance, the peak spike force and the peak ``|u|`` of each.

Stable-Baselines3 and torch are the optional extra ``mjworm[rl]``: they are imported inside
the functions that need them.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mjworm.errors import ParameterError, UsageError
from mjworm.suite import build_environment
from mjworm.suite.gym import WormEnv, WormVectorEnv
from mjworm.suite.policies import TransitionPolicy

MODEL_FILE = "model.zip"
NORMALIZATION_FILE = "normalization.pkl"
CURVE_FILE = "learning_curve.json"
CURVE_PLOT = "learning_curve.png"
RESULTS_FILE = "evaluation.json"


def _require_sb3():
    try:
        import stable_baselines3
        import torch
    except ImportError as exc:
        raise UsageError("training needs Stable-Baselines3 and torch: "
                         "pip install torch --index-url https://download.pytorch.org/whl/cpu, "
                         "then pip install 'mjworm[rl]' (docs/learning.md)") from exc
    return stable_baselines3, torch


def sb3_vec_env(vector: WormVectorEnv):
    """The vector environment as a Stable-Baselines3 ``VecEnv`` (same-step autoreset).

    It also keeps the raw rewards, for a learning curve in the task's own units.
    """
    _require_sb3()
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv

    class WormSb3VecEnv(VecEnv):
        def __init__(self, env: WormVectorEnv) -> None:
            self.env = env
            super().__init__(env.num_envs, env.single_observation_space,
                             env.single_action_space)
            self._actions: np.ndarray | None = None
            self.reward_sum = 0.0
            self.reward_count = 0

        def reset(self):
            seed = self._seeds[0] if any(s is not None for s in self._seeds) else None
            observation, _ = self.env.reset(seed=seed)
            self._reset_seeds()
            return observation.astype(np.float32)

        def step_async(self, actions) -> None:
            self._actions = np.asarray(actions, dtype=np.float64)

        def step_wait(self):
            observation, reward, terminated, truncated, info = self.env.step(self._actions)
            self.reward_sum += float(reward.sum())
            self.reward_count += reward.size
            done = terminated | truncated
            infos = [{} for _ in range(self.num_envs)]
            for worm in np.flatnonzero(done):
                infos[worm]["terminal_observation"] = info["final_obs"][worm].astype(np.float32)
                infos[worm]["TimeLimit.truncated"] = bool(truncated[worm])
            return observation.astype(np.float32), reward.astype(np.float32), done, infos

        def close(self) -> None:
            self.env.close()

        def get_attr(self, attr_name, indices=None):
            return [getattr(self.env, attr_name)] * len(self._get_indices(indices))

        def set_attr(self, attr_name, value, indices=None) -> None:
            setattr(self.env, attr_name, value)

        def env_method(self, method_name, *args, indices=None, **kwargs):
            return [getattr(self.env, method_name)(*args, **kwargs)]

        def env_is_wrapped(self, wrapper_class, indices=None):
            return [False] * len(self._get_indices(indices))

        def take_mean_reward(self) -> float:
            """The mean raw reward per worm step since the last call."""
            mean = self.reward_sum / max(self.reward_count, 1)
            self.reward_sum, self.reward_count = 0.0, 0
            return mean

    return WormSb3VecEnv(vector)


@dataclass
class TrainingSettings:
    """What :func:`train` does; ``minutes`` caps the wall-clock time of the learning."""

    task: str = "gait"
    minutes: float = 45.0
    timesteps: int | None = None  # worm steps; None: until ``minutes`` are spent
    num_envs: int = 16
    backend: str = "ode"
    seed: int = 0
    n_steps: int = 256  # per worm and update
    batch_size: int = 1024
    n_epochs: int = 5
    learning_rate: float = 3e-4
    gamma: float = 0.99
    net: tuple[int, ...] = (64, 64)
    torch_threads: int = 1

    def __post_init__(self) -> None:
        if not (isinstance(self.minutes, int | float) and 0 < self.minutes < math.inf):
            raise ParameterError("minutes", self.minutes, "must be a number > 0")
        if self.timesteps is not None and not (isinstance(self.timesteps, int)
                                               and self.timesteps > 0):
            raise ParameterError("timesteps", self.timesteps, "must be an integer > 0")
        if not (isinstance(self.num_envs, int) and self.num_envs >= 1):
            raise ParameterError("num_envs", self.num_envs, "must be an integer >= 1")


def train(settings: TrainingSettings, out: Path, task_kwargs: dict | None = None,
          report: Callable[[str], None] = print) -> dict:
    """Train PPO on the task; writes the model, normalisation and learning curve into ``out``.

    Returns the learning curve: per update the worm steps so far, the wall time, the mean
    reward per step since the last update and the mean return of the last 100 episodes.
    """
    sb3, torch = _require_sb3()
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    torch.set_num_threads(settings.torch_threads)
    out.mkdir(parents=True, exist_ok=True)
    vector = WormVectorEnv(settings.num_envs, settings.task, backend=settings.backend,
                           **(task_kwargs or {}))
    raw = sb3_vec_env(vector)
    raw.seed(settings.seed)
    monitor = VecMonitor(raw)
    env = VecNormalize(monitor, norm_obs=True, norm_reward=True, clip_obs=10.0,
                       gamma=settings.gamma)
    batch_size = min(settings.batch_size, settings.n_steps * settings.num_envs)
    model = sb3.PPO("MlpPolicy", env, n_steps=settings.n_steps, batch_size=batch_size,
                    n_epochs=settings.n_epochs, learning_rate=settings.learning_rate,
                    gamma=settings.gamma, gae_lambda=0.95, clip_range=0.2, ent_coef=0.0,
                    policy_kwargs={"net_arch": list(settings.net)}, seed=settings.seed,
                    device="cpu", verbose=0)
    curve: list[dict] = []
    started = time.monotonic()
    deadline = started + 60.0 * settings.minutes

    def save() -> None:
        model.save(out / MODEL_FILE)
        env.save(str(out / NORMALIZATION_FILE))
        (out / CURVE_FILE).write_text(json.dumps(
            {"settings": asdict(settings), "task_kwargs": task_kwargs or {},
             "integration": asdict(vector.scenario.integration), "curve": curve},
            indent=1) + "\n")

    class Progress(BaseCallback):
        def _on_step(self) -> bool:
            return time.monotonic() < deadline

        def _on_rollout_end(self) -> None:
            # Stable-Baselines3's ep_rew_mean: the mean return of the last 100 episodes
            returns = [e["r"] for e in self.model.ep_info_buffer]
            point = {"steps": int(self.num_timesteps), "seconds": time.monotonic() - started,
                     "mean_reward": raw.take_mean_reward(),
                     "episode_return": float(np.mean(returns)) if returns else None,
                     "episodes": int(monitor.episode_count)}
            curve.append(point)
            if len(curve) % 20 == 0:
                save()
                report(f"{point['steps']:>10,} steps  {point['seconds'] / 60:5.1f} min  "
                       f"mean reward {point['mean_reward']:.4f}  "
                       f"episodes {point['episodes']}")

    budget = settings.timesteps if settings.timesteps is not None else 10**12
    try:
        model.learn(total_timesteps=budget, callback=Progress())
    finally:
        save()
        plot_curve(curve, out / CURVE_PLOT, title=f"PPO on worm/{settings.task}")
    return {"curve": curve, "settings": asdict(settings)}


def plot_curve(curve: Sequence[dict], path: Path, title: str = "") -> None:
    """The learning curve as a PNG: mean reward per step and episode returns against steps."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    fig, left = plt.subplots(figsize=(7, 4), dpi=110)
    if curve:
        steps = np.array([p["steps"] for p in curve]) / 1e6
        left.plot(steps, [p["mean_reward"] for p in curve], color="tab:blue", lw=1)
        left.set_ylabel("mean reward per control step", color="tab:blue")
        right = left.twinx()
        returns = [(s, p["episode_return"]) for s, p in zip(steps, curve, strict=True)
                   if p["episode_return"] is not None]
        if returns:
            right.plot(*zip(*returns, strict=True), "o-", color="tab:orange", ms=3, lw=1)
        right.set_ylabel("episode return (mean of the last 100)", color="tab:orange")
    left.set_xlabel("worm control steps (millions)")
    left.set_title(title)
    left.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


@dataclass
class Outcome:
    """One episode of a policy: return, distance and peak loads."""

    seed: int
    episode_return: float
    distance: float  # m, mean-position advance
    peak_spike_force: float  # N
    peak_actuator_force: float  # N, peak |u|
    over_limits: float  # fraction of control steps with F_Z above F_Z,max or |u| above u_max
    mean_gait: float  # the time-mean of the gait's a
    final_gait: int


def _episode(env: WormEnv, seed: int, act: Callable[[np.ndarray, dict], np.ndarray]
             ) -> Outcome:
    observation, info = env.reset(seed=seed)
    limits = env.scenario.transition
    loop = env.dm_env.physics.closed_loop
    total, spike, force, done, steps, over, gait_sum = 0.0, 0.0, 0.0, False, 0, 0, 0.0
    while not done:
        observation, reward, terminated, truncated, info = env.step(act(observation, info))
        total += reward
        spike = max(spike, info["peak_spike_force"])
        force = max(force, info["peak_actuator_force"])
        over += (info["peak_spike_force"] > limits.spike_force_max
                 or info["peak_actuator_force"] > limits.actuator_force_max)
        gait_sum += float(loop.gait_a[0])
        steps += 1
        done = terminated or truncated
    return Outcome(seed=seed, episode_return=total, distance=info["distance"],
                   peak_spike_force=spike, peak_actuator_force=force,
                   over_limits=over / steps, mean_gait=gait_sum / steps,
                   final_gait=int(loop.gait_a[0]))


def evaluate(folder: Path, seeds: Sequence[int], task_kwargs: dict | None = None,
             report: Callable[[str], None] = print) -> dict:
    """The trained policy of ``folder`` and the paper's TransitionPolicy over ``seeds``.

    Both run on the MuJoCo environment with the same random starts; the trained policy acts
    deterministically on observations normalised with the training's statistics.
    """
    sb3, _ = _require_sb3()
    from stable_baselines3.common.vec_env import VecNormalize

    saved = json.loads((folder / CURVE_FILE).read_text())
    task = saved["settings"]["task"]
    kwargs = {**saved.get("task_kwargs", {}), **(task_kwargs or {})}
    model = sb3.PPO.load(folder / MODEL_FILE, device="cpu")
    stats = VecNormalize.load(str(folder / NORMALIZATION_FILE),
                              sb3_vec_env(WormVectorEnv(1, task, **kwargs)))
    stats.training = False

    def learned(observation: np.ndarray, info: dict) -> np.ndarray:
        normalised = stats.normalize_obs(observation[None].astype(np.float32))
        return model.predict(normalised, deterministic=True)[0][0]

    env = WormEnv(task, **kwargs)
    # the paper's transition reads the -v0 observations (time, interval loads): the same
    # physics and starts, whichever observations the trained policy had
    baseline = WormEnv(task, **{**kwargs, "physical_actions": True, "egocentric": False})
    paper = TransitionPolicy(baseline.scenario)
    names = ("trained PPO", "paper's TransitionPolicy")
    rows: dict[str, list[Outcome]] = {name: [] for name in names}
    for seed in seeds:
        rows[names[0]].append(_episode(env, seed, learned))
        rows[names[1]].append(_episode(baseline, seed,
                                       lambda observation, info: paper(baseline.time_step)))
        report(f"seed {seed}: " + "; ".join(f"{name}: {rows[name][-1]}" for name in names))
    summary = {name: _summary(outcomes) for name, outcomes in rows.items()}
    trained_at = saved.get("integration")
    if trained_at is not None and trained_at != asdict(env.scenario.integration):
        report(f"note: trained at {trained_at}, evaluated at "
               f"{asdict(env.scenario.integration)}")
    result = {"task": task, "task_kwargs": kwargs, "seeds": list(seeds),
              "integration": asdict(env.scenario.integration),
              "trained_integration": trained_at, "summary": summary,
              "episodes": {name: [asdict(o) for o in outcomes]
                           for name, outcomes in rows.items()}}
    (folder / RESULTS_FILE).write_text(json.dumps(result, indent=1) + "\n")
    return result


def _summary(outcomes: Sequence[Outcome]) -> dict[str, Any]:
    def stat(name: str) -> dict[str, float]:
        values = np.array([getattr(o, name) for o in outcomes], dtype=float)
        return {"mean": float(values.mean()), "std": float(values.std())}

    return {name: stat(name) for name in ("episode_return", "distance", "peak_spike_force",
                                          "peak_actuator_force", "over_limits", "mean_gait")}


def format_table(result: dict) -> str:
    """The evaluation as a Markdown table (mean +- std over the seeds)."""
    lines = ["| policy | mean return | distance (m) | peak spike force (N) | peak abs(u) (N) "
             "| steps over a limit | mean a |", "|---|---|---|---|---|---|---|"]
    for name, s in result["summary"].items():
        cells = [f"{s[k]['mean']:.1f} ± {s[k]['std']:.1f}" for k in
                 ("episode_return", "distance", "peak_spike_force", "peak_actuator_force")]
        cells.append(f"{100 * s['over_limits']['mean']:.1f} %")
        cells.append(f"{s['mean_gait']['mean']:.2f}")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def check_task(task: str) -> None:
    """A UsageError unless ``task`` is a suite task."""
    try:
        build_environment("worm", task)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
