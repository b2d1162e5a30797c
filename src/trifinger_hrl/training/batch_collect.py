"""One worker of batched SAC training: planner decisions of N lockstep MuJoCo episodes.

A *round* is one ``decisions.DecisionProcess`` of official episodes on a
``BatchedMujocoPlatform`` with ``ClosedFormKinematics``, as ``rollout`` runs them: the
MDP ``HighLevelEnv`` runs with one episode. The due episodes get their actions
together. Each decision becomes one transition ``(o_j, a_j, r_j, o_{j+1}, done)``, with
the process's reward ``r_j`` and ``done`` at the episode's end. Every ``sync_ticks``
ticks (and at the end) the worker hands the transitions closed so far to the trainer
and waits for the actor it is to sample from next, so the actor that acts is never more
than ``sync_ticks`` of simulated time behind the learner.

Rows ``0 … n_train − 1`` are training episodes (actions sampled from SAC's squashed
Gaussian, or uniform before learning starts); the rows after them are evaluation
episodes of the round's frozen deterministic actor, whose transitions are not kept.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from trifinger_hrl.control.finger_chain import ClosedFormKinematics
from trifinger_hrl.planner.contact_space import ACTION_DIM
from trifinger_hrl.planner.learned import ContactPlannerPolicy
from trifinger_hrl.planner.numpy_actor import NumpyActor
from trifinger_hrl.planner.observation import OBS_DIM
from trifinger_hrl.platform.mujoco_batch import BatchedMujocoPlatform
from trifinger_hrl.platform.randomized import cube_mass_and_mu
from trifinger_hrl.training.decisions import DecisionProcess
from trifinger_hrl.training.env import EpisodeDraw, PlannerEnvConfig
from trifinger_hrl.training.planner_evaluation import evaluate_planner
from trifinger_hrl.training.training_log import EpisodeSummary

#: SB3's clamp of the actor's log standard deviation (``stable_baselines3.sac.policies``)
LOG_STD_MIN, LOG_STD_MAX = -20.0, 2.0


@dataclass(frozen=True, eq=False)
class GaussianActor:
    """SAC's stochastic actor: ``a = tanh(μ(o) + exp(clip(W_σ h_K(o) + b_σ)) ⊙ ε)``,
    ε ~ N(0, I), as SB3's squashed diagonal Gaussian samples it; ``mean`` gives ``μ``
    (and ``h_K``) and is the deterministic actor."""

    mean: NumpyActor
    log_std_weight: np.ndarray  # W_σ, (action_dim, n_K)
    log_std_bias: np.ndarray  # b_σ, (action_dim,)

    def sample(self, observations: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(k, action_dim) actions in (−1, 1) for (k, observation_dim) observations."""
        h = self.mean.features(observations)
        mu = h @ self.mean.mu_weight.T + self.mean.mu_bias
        log_std = np.clip(h @ self.log_std_weight.T + self.log_std_bias, LOG_STD_MIN, LOG_STD_MAX)
        return np.tanh(mu + np.exp(log_std) * rng.standard_normal(mu.shape))


@dataclass(frozen=True)
class RoundPlan:
    """What the trainer asks of a worker for one round."""

    train: tuple[EpisodeDraw, ...]
    evaluate: tuple[EpisodeDraw, ...]
    actor: GaussianActor | None  # None: uniform random actions (before learning starts)
    eval_actor: NumpyActor  # the deterministic actor the evaluation rows follow
    noise_seed: tuple[int, ...]  # entropy of the sampling noise's generator


@dataclass
class Transitions:
    """Closed transitions, one row each (SB3 replay-buffer fields)."""

    observations: list[np.ndarray] = field(default_factory=list)
    actions: list[np.ndarray] = field(default_factory=list)
    rewards: list[float] = field(default_factory=list)
    next_observations: list[np.ndarray] = field(default_factory=list)
    dones: list[bool] = field(default_factory=list)
    tracking: list[float] = field(default_factory=list)  # the paper-reward part of each
    episodes: list[int] = field(default_factory=list)  # training row of each

    def __len__(self) -> int:
        return len(self.rewards)


@dataclass(frozen=True)
class Segment:
    """What a worker hands over at a synchronisation point."""

    transitions: Transitions
    final: bool  # the round's episodes are over
    train_episodes: tuple[EpisodeSummary, ...] = ()  # at the end of the round
    eval_episodes: tuple[EpisodeSummary, ...] = ()


class RoundRunner:
    """Runs one round's episodes, closing a transition at every decision."""

    def __init__(
        self, config: PlannerEnvConfig, plan: RoundPlan, kinematics: ClosedFormKinematics
    ) -> None:
        self.config, self.plan = config, plan
        draws = [d.draw(config) for d in plan.train + plan.evaluate]
        trajectories = [trajectory for trajectory, _ in draws]
        self.n_train, n = len(plan.train), len(draws)
        self.policy = ContactPlannerPolicy(None, config.skill, n=n, kinematics=kinematics)
        self.dynamics = [dynamics for _, dynamics in draws]
        self.process = DecisionProcess(
            self.policy,
            trajectories,
            BatchedMujocoPlatform(self.dynamics),
            config.n_steps,
            config.drop_penalty,
        )
        self.actor = plan.actor
        self.rng = np.random.default_rng(list(plan.noise_seed))
        self.pending_obs = np.zeros((self.n_train, OBS_DIM), np.float32)
        self.pending_action = np.zeros((self.n_train, ACTION_DIM), np.float32)
        self.tracking_sum = np.zeros(self.n_train)
        self.return_sum = np.zeros(self.n_train)
        self.closed = Transitions()

    def segments(self, sync_ticks: int):
        """The whole round, as a generator: it yields the segment of each hand-over and
        receives (``send``) the actor to sample from next; the last segment is final."""
        process, loop = self.process, self.process.loop
        self._choose(self._close_due())
        while True:
            process.run_to_decision(stop_k=(loop.k // sync_ticks + 1) * sync_ticks)
            if process.done:
                yield self._final_segment()
                return
            observations = self._close_due()
            if loop.k % sync_ticks == 0:
                self.actor = yield Segment(self._take_closed(), final=False)
            self._choose(observations)

    def _close_due(self) -> dict[int, np.ndarray]:
        """Observations of the due rows; their open training transitions are closed."""
        process, observations = self.process, {}
        camera = process.camera
        for i in map(int, process.due):
            observations[i] = o = process.observation(i, camera)
            if i < self.n_train and process.is_open(i):
                self._close(i, o, done=False)
        return observations

    def _choose(self, observations: dict[int, np.ndarray]) -> None:
        rows = sorted(observations)
        train = [i for i in rows if i < self.n_train]
        evaluate = [i for i in rows if i >= self.n_train]
        if train:
            o = np.stack([observations[i] for i in train])
            if self.actor is None:
                actions = self.rng.uniform(-1.0, 1.0, (len(train), ACTION_DIM))
            else:
                actions = self.actor.sample(o, self.rng)
            for j, i in enumerate(train):
                self.process.decide(i, actions[j])
                self.pending_obs[i], self.pending_action[i] = o[j], actions[j]
        for i in evaluate:
            self.process.decide(i, self.plan.eval_actor(observations[i]))

    def _close(self, i: int, next_obs: np.ndarray, done: bool) -> None:
        outcome = self.process.close(i)
        tracking, reward = outcome.tracking, outcome.reward
        c = self.closed
        c.observations.append(self.pending_obs[i].copy())
        c.actions.append(self.pending_action[i].copy())
        c.rewards.append(reward)
        c.next_observations.append(next_obs)
        c.dones.append(done)
        c.tracking.append(tracking)
        c.episodes.append(i)
        self.tracking_sum[i] += tracking
        self.return_sum[i] += reward

    def _take_closed(self) -> Transitions:
        closed, self.closed = self.closed, Transitions()
        return closed

    def _final_segment(self) -> Segment:
        process = self.process
        for i in range(self.n_train):
            if process.is_open(i):
                self._close(i, process.observation(i), done=True)
        results = process.loop.results()
        summaries = [
            EpisodeSummary(
                r.score,
                r.drops,
                float(self.tracking_sum[i]) if i < self.n_train else 0.0,
                float(self.return_sum[i]) if i < self.n_train else 0.0,
                *cube_mass_and_mu(self.dynamics[i]),
            )
            for i, r in enumerate(results)
        ]
        return Segment(
            self._take_closed(),
            final=True,
            train_episodes=tuple(summaries[: self.n_train]),
            eval_episodes=tuple(summaries[self.n_train :]),
        )


class RoundWorker:
    """One worker's share of every round, where the trainer's engine runs it (a Ray
    actor, or the trainer's own process for one worker): ``start`` a round's plan, then
    ``advance`` with each new actor; both return the segment up to the next hand-over."""

    def __init__(self, config: PlannerEnvConfig, sync_ticks: int) -> None:
        self.config, self.sync_ticks = config, sync_ticks
        self.kinematics = ClosedFormKinematics()
        self._round = None

    def start(self, plan: RoundPlan) -> Segment:
        runner = RoundRunner(self.config, plan, self.kinematics)
        self._round = runner.segments(self.sync_ticks)
        return next(self._round)

    def advance(self, actor: GaussianActor | None) -> Segment:
        return self._round.send(actor)

    def evaluate(
        self, draws: tuple[EpisodeDraw, ...], actor: NumpyActor
    ) -> tuple[EpisodeSummary, ...]:
        """Evaluation rows only, following ``actor``; their summaries."""
        return evaluate_planner(actor, self.config, draws, self.kinematics)
