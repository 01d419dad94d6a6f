"""The training runner: owns the loop, timing, logging (TensorBoard, tqdm) and checkpoints.

--algo bc:   BC epochs on the training pairs.
--algo gail: optional BC warm start, then iterations of
               collect num_steps transitions (env reset at each iteration's start with
               iteration_seed(seed, it), so a resumed run draws the same episodes)
               -> D update (d_epochs) -> reward r = GAIL reward of (s, a)  [the one plug-in point]
               -> GAE -> PPO update.
Files in RUN/: config.json (hyperparameters, dumped once), checkpoint.pt (atomic, every
checkpoint_every iterations / epochs), policy.pt (final, weights_only-loadable), metrics.json,
tb/ (TensorBoard: losses/*, charts/*).
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import asdict, dataclass, field

import numpy as np
import torch

from gail_footstep.learning.algorithms import BC, GAIL, PPO, BCConfig, GAILConfig, PPOConfig
from gail_footstep.learning.algorithms.bc import foothold_error_m, imitation_loss
from gail_footstep.learning.models import ActorCritic, Discriminator
from gail_footstep.learning.runners.checkpoint import (
    CHECKPOINT_FORMAT, FORMAT_VERSION, POLICY_FORMAT, CheckpointError, load_checkpoint, save_atomic,
)
from gail_footstep.learning.storage import RolloutStorage
from gail_footstep.learning.utils.seeding import iteration_seed, seed_everything


@dataclass(frozen=True)
class TrainConfig:
    """Everything one training run depends on (dumped to RUN/config.json)."""

    algo: str = "gail"
    """'gail' or 'bc'."""
    seed: int = 0
    """Seeds torch, numpy, the env and the split."""
    iterations: int = 30
    """GAIL iterations (one rollout + one D and one PPO update each) [-]."""
    num_steps: int = 512
    """Transitions (sets of steps) per rollout [-]."""
    bc_warm_start: bool = True
    """GAIL only: start the generator from BC on the same pairs."""
    init_log_std: float = -2.5
    """Initial log std of the policy (normalised action units) [-]. exp(-2.5) = 0.08 std_a, about
    1 cm in x: at exp(-1) = 0.37 (~4 cm) most sampled sets failed the 4 cm edge / 1 cm riser
    checks at once, so GAIL saw ~2-set episodes and drifted away from the BC warm start."""
    hidden: int = 128
    """Width of the MLP layers [-]."""
    actor: str = "cnn"
    """The actor network: "cnn" (the whole view) or "per_leg" (one network shared by the legs over
    the terrain ahead of each foot; footstep mode), learning.models.ACTORS [-]."""
    holdout_fraction: float = 0.15
    """Fraction of demonstration episodes held out for the open-loop error [-]."""
    checkpoint_every: int = 5
    """Iterations (GAIL) or epochs (BC) between checkpoints [-]."""
    ppo: PPOConfig = field(default_factory=PPOConfig)
    gail: GAILConfig = field(default_factory=GAILConfig)
    bc: BCConfig = field(default_factory=BCConfig)

    def __post_init__(self) -> None:
        from gail_footstep.learning.models import ACTORS

        if self.actor not in ACTORS:
            raise ValueError(f"actor: must be one of {ACTORS}, got {self.actor!r}")
        if self.algo not in ("gail", "bc"):
            raise ValueError(f"algo: must be 'gail' or 'bc', got {self.algo!r}")
        if int(self.iterations) < 0 or int(self.num_steps) < 4:
            raise ValueError("iterations: must be >= 0; num_steps: must be >= 4")
        if not 0.0 <= self.holdout_fraction < 1.0:
            raise ValueError(f"holdout_fraction: must be in [0, 1), got {self.holdout_fraction}")

    def to_dict(self) -> dict:
        return asdict(self)


def _to_tensor_obs(obs: dict) -> dict:
    return {k: torch.as_tensor(np.asarray(v), dtype=torch.float32).unsqueeze(0) for k, v in obs.items()}


class _NullWriter:
    def add_scalar(self, *a, **k) -> None:
        pass

    def add_text(self, *a, **k) -> None:
        pass

    def close(self) -> None:
        pass


class Runner:
    """Runner(config, demos, env, out_dir).train(resume) -> metrics dict."""

    def __init__(self, config: TrainConfig, demos, env, out_dir: str, tensorboard: bool = True, progress: bool = True,
                 extra_config: dict | None = None, heldout=None):
        """heldout: a DemoSet to measure the open-loop error on, all of `demos` then being trained
        on (`gail-footstep dagger` keeps the bags' held-out episodes fixed while pairs are added);
        None: holdout_fraction of demos' episodes, split by config.seed."""
        self.cfg, self.env, self.out = config, env, out_dir
        self.extra_config = extra_config or {}
        self.gen = seed_everything(config.seed)
        if heldout is None:
            self.train_demos, self.heldout = demos.split(config.holdout_fraction, config.seed)
        else:
            self.train_demos, self.heldout = demos, heldout
        if len(self.train_demos) == 0:
            raise ValueError("no training pairs after the held-out split")
        obs0 = self.train_demos.obs
        self.map_shape = tuple(obs0["map"].shape[1:]) if "map" in obs0 else None
        self.feet_dim, self.action_dim = obs0["feet"].shape[1], self.train_demos.actions.shape[1]
        self.ac = ActorCritic(self.feet_dim, self.action_dim, self.map_shape, config.hidden, config.init_log_std,
                              config.actor, self.extra_config.get("view"))
        if config.actor == "per_leg_bins" and config.bc.loss != "bins":
            raise ValueError(f"bc.loss: the per_leg_bins actor learns with the 'bins' loss, got {config.bc.loss!r}")
        self.ac.feet_norm.fit(self.train_demos.obs["feet"])
        self.ac.act_norm.fit(self.train_demos.actions)
        self.D = Discriminator(self.feet_dim, self.action_dim, self.map_shape, config.hidden)
        self.ppo, self.gail, self.bc = (
            PPO(self.ac, config.ppo),
            GAIL(self.D, self.ac, config.gail),
            BC(self.ac, config.bc),
        )
        self.progress = progress
        self.writer = _NullWriter()
        if tensorboard:
            from torch.utils.tensorboard import SummaryWriter

            self.writer = SummaryWriter(os.path.join(out_dir, "tb"))
        self.phase, self.done_units, self.history = "bc", 0, []
        self.best_bc = None  # BCConfig.keep_best: {"score", "epoch", "actor_critic"}
        self.elapsed_s = 0.0

    # ------------------------------------------------------------------ checkpoints
    def _state(self) -> dict:
        return {
            "format": CHECKPOINT_FORMAT, "version": FORMAT_VERSION, "config": self.cfg.to_dict(),
            "phase": self.phase, "done_units": self.done_units, "elapsed_s": self.elapsed_s,
            "actor_critic": self.ac.state_dict(), "discriminator": self.D.state_dict(),
            "opt_ppo": self.ppo.optimizer.state_dict(), "opt_gail": self.gail.optimizer.state_dict(),
            "opt_bc": self.bc.optimizer.state_dict(), "ppo_lr": self.ppo.lr,
            "rng_torch": torch.get_rng_state(), "rng_gen": self.gen.get_state(), "history": self.history,
            "best_bc": self.best_bc,
        }

    def _restore(self, path: str) -> None:
        s = load_checkpoint(path)
        if s["config"] != self.cfg.to_dict():
            diff = sorted(k for k in s["config"] if s["config"][k] != self.cfg.to_dict().get(k))
            raise CheckpointError(
                f"{path}: written with a different configuration (differs in {diff}); use a new --out"
            )
        self.ac.load_state_dict(s["actor_critic"])
        self.D.load_state_dict(s["discriminator"])
        self.ppo.optimizer.load_state_dict(s["opt_ppo"])
        self.gail.optimizer.load_state_dict(s["opt_gail"])
        self.bc.optimizer.load_state_dict(s["opt_bc"])
        self.ppo.lr = s["ppo_lr"]
        torch.set_rng_state(s["rng_torch"])
        self.gen.set_state(s["rng_gen"])
        self.phase, self.done_units, self.history = s["phase"], s["done_units"], list(s["history"])
        self.best_bc = s.get("best_bc")
        self.elapsed_s = float(s["elapsed_s"])

    def checkpoint_path(self) -> str:
        return os.path.join(self.out, "checkpoint.pt")

    def policy_dict(self) -> dict:
        """The final policy file's payload (weights_only-loadable)."""
        return {
            "format": POLICY_FORMAT, "version": FORMAT_VERSION, "algo": self.cfg.algo,
            "feet_dim": self.feet_dim, "action_dim": self.action_dim,
            "map_shape": list(self.map_shape) if self.map_shape else None, "hidden": self.cfg.hidden,
            "view": self.extra_config.get("view"), "actor": self.cfg.actor, "bins": self.ac.bins.to_dict(),
            "actor_critic": self.ac.state_dict(),
        }

    # ------------------------------------------------------------------ loop
    def _open_loop(self) -> dict:
        if len(self.heldout) == 0:
            return {}
        e = foothold_error_m(self.ac, self.heldout)
        return {"foothold_error_median_cm": 100 * float(e.median()), "foothold_error_mean_cm": 100 * float(e.mean())}

    def _bc_regulariser(self):
        """n -> gail.bc_coef * the BC loss (bc.loss, algorithms.bc.imitation_loss) over n expert
        pairs drawn with the run's generator."""

        def loss(n: int) -> torch.Tensor:
            obs, actions = self.train_demos.sample(n, self.gen)
            return self.cfg.gail.bc_coef * imitation_loss(self.ac, obs, actions, self.cfg.bc.loss)

        return loss

    def _track_best_bc(self, scalars: dict, last_epoch: bool) -> None:
        """BCConfig.keep_best: remember the actor of the epoch with the lowest held-out open-loop
        error (the first _open_loop figure); after the last BC epoch, put it back."""
        if not (self.cfg.bc.keep_best and len(self.heldout)):
            return
        score = next(iter(self._open_loop().values()))
        if self.best_bc is None or score < self.best_bc["score"]:
            self.best_bc = {"score": float(score), "epoch": self.done_units + 1,
                            "actor_critic": {k: v.clone() for k, v in self.ac.state_dict().items()}}
        if last_epoch:
            self.ac.load_state_dict(self.best_bc["actor_critic"])
            scalars["charts/bc_best_epoch"] = float(self.best_bc["epoch"])

    def _log(self, step: int, scalars: dict) -> None:
        for k, v in scalars.items():
            self.writer.add_scalar(k, v, step)

    def write_policy(self) -> dict:
        """Write RUN/policy.pt (atomically) from the generator as it stands; returns its open-loop
        figures on the held-out pairs. train() calls it at the end; `train --stop-after` after a
        stop."""
        save_atomic(self.policy_dict(), os.path.join(self.out, "policy.pt"))
        return self._open_loop()

    def train(self, resume: bool = False, stop_after: int | None = None) -> dict:
        """Run to the end (or, for tests and time-boxed runs, stop like a kill after `stop_after`
        units, a checkpoint having been written there) and write policy.pt and metrics.json."""
        os.makedirs(self.out, exist_ok=True)
        if resume and os.path.exists(self.checkpoint_path()):
            self._restore(self.checkpoint_path())
        else:
            with open(os.path.join(self.out, "config.json"), "w") as f:
                json.dump({**self.cfg.to_dict(), **self.extra_config}, f, indent=2, sort_keys=True)
            self.writer.add_text("hyperparameters", json.dumps(self.cfg.to_dict(), indent=2))
        t_start = time.perf_counter() - self.elapsed_s
        bc_epochs = self.cfg.bc.epochs if (self.cfg.algo == "bc" or self.cfg.bc_warm_start) else 0
        total = bc_epochs + (self.cfg.iterations if self.cfg.algo == "gail" else 0)
        bar = None
        if self.progress:
            from tqdm import tqdm

            bar = tqdm(total=total, initial=self.done_units, desc=f"train {self.cfg.algo}", unit="it")
        while self.done_units < total:
            if stop_after is not None and self.done_units >= stop_after:  # resumed at or past the stop
                return {"stopped_at": self.done_units}
            unit = self.done_units
            if unit < bc_epochs:
                self.phase = "bc"
                loss = self.bc.epoch(self.train_demos, self.gen)
                scalars = {"losses/bc": loss, **{f"charts/{k}": v for k, v in self._open_loop().items()}}
                self._track_best_bc(scalars, last_epoch=unit == bc_epochs - 1)
            else:
                self.phase = "gail"
                scalars = self._gail_iteration(unit - bc_epochs)
            self.done_units += 1
            self.elapsed_s = time.perf_counter() - t_start
            scalars["charts/elapsed_s"] = self.elapsed_s
            self._log(self.done_units, scalars)
            self.history.append({"unit": self.done_units, **{k: float(v) for k, v in scalars.items()}})
            if self.done_units % self.cfg.checkpoint_every == 0 or self.done_units == total:
                save_atomic(self._state(), self.checkpoint_path())
            if bar is not None:
                bar.update(1)
                bar.set_postfix({k.split("/")[-1]: f"{v:.3g}" for k, v in list(scalars.items())[:3]})
            if stop_after is not None and self.done_units >= stop_after:
                save_atomic(self._state(), self.checkpoint_path())
                return {"stopped_at": self.done_units}
        if bar is not None:
            bar.close()
        open_loop = self.write_policy()
        metrics = {"algo": self.cfg.algo, "train_time_s": self.elapsed_s, "train_pairs": len(self.train_demos),
                   "heldout_pairs": len(self.heldout), **open_loop}
        last_gail = [h for h in self.history if "losses/discriminator" in h]
        if last_gail:
            for k in (
                "charts/d_accuracy_expert",
                "charts/d_accuracy_policy",
                "charts/episode_success",
                "charts/reward_mean",
            ):
                metrics[k.split("/")[-1]] = last_gail[-1].get(k)
        with open(os.path.join(self.out, "metrics.json"), "w") as f:
            json.dump(metrics, f, indent=2, sort_keys=True)
        self.writer.close()
        return metrics

    def _gail_iteration(self, it: int) -> dict:
        cfg = self.cfg
        t0 = time.perf_counter()
        obs, _ = self.env.reset(seed=iteration_seed(cfg.seed, it))
        storage = None
        ep_len, ep_lens, ends = 0, [], {"success": 0, "failure": 0, "limit": 0}
        with torch.no_grad():
            while storage is None or not storage.full:
                o = _to_tensor_obs(obs)
                dist = self.ac.distribution(o)
                params = dist.params()[0]
                if storage is None:
                    storage = RolloutStorage(
                        cfg.num_steps,
                        {k: tuple(v.shape[1:]) for k, v in self.train_demos.obs.items()},
                        self.action_dim,
                        param_dim=int(params.shape[0]),
                    )
                # u ~ pi(. | s) from the run's own generator (not torch's global RNG), so runs in one
                # process do not disturb each other and a resumed run continues exactly.
                u = dist.sample(self.gen)
                value = self.ac.value(o)[0]
                a = self.ac.act_norm.inverse(u)[0].numpy()
                nobs, r, term, trunc, info = self.env.step(a)
                boot = float(self.ac.value(_to_tensor_obs(nobs))[0]) if trunc and not term else 0.0
                storage.add(o, u[0], dist.log_prob(u)[0], value, params, r, term, trunc, boot)
                ep_len += 1
                if term or trunc:
                    ends["failure" if term else ("success" if info.get("success") else "limit")] += 1
                    ep_lens.append(ep_len)
                    ep_len = 0
                    nobs, _ = self.env.reset(seed=iteration_seed(cfg.seed, it) + len(ep_lens))
                obs = nobs
            last_value = self.ac.value(_to_tensor_obs(obs))[0]
        t_collect = time.perf_counter() - t0
        d_stats = self.gail.update(storage, self.train_demos, self.gen)
        # The plug-in point: the discriminator's reward replaces the env's.
        storage.rewards = self.gail.reward(storage.obs, storage.actions_u)
        storage.compute_returns(last_value, cfg.ppo.gamma, cfg.ppo.lam)
        p_stats = self.ppo.update(storage, self.gen, self._bc_regulariser() if cfg.gail.bc_coef > 0.0 else None)
        n_eps = max(sum(ends.values()), 1)
        with torch.no_grad():
            ev = 1.0 - float(torch.var(storage.returns - storage.values) / (torch.var(storage.returns) + 1e-8))
        return {
            "losses/discriminator": d_stats["loss"],
            "losses/grad_penalty": d_stats["grad_penalty"],
            "losses/surrogate": p_stats["surrogate"],
            "losses/value": p_stats["value"],
            "losses/bc_regulariser": p_stats["aux"],
            "charts/d_accuracy_expert": d_stats["accuracy_expert"],
            "charts/d_accuracy_policy": d_stats["accuracy_policy"],
            "charts/d_entropy": d_stats["entropy"],
            "charts/reward_mean": float(storage.rewards.mean()),
            "charts/reward_std": float(storage.rewards.std()),
            "charts/env_reward_mean": float(storage.env_rewards.mean()),
            "charts/entropy": p_stats["entropy"],
            "charts/kl": p_stats["kl"],
            "charts/clip_fraction": p_stats["clip_fraction"],
            "charts/learning_rate": p_stats["learning_rate"],
            "charts/explained_variance": ev,
            "charts/episode_length": float(np.mean(ep_lens)) if ep_lens else float(ep_len),
            "charts/episode_success": ends["success"] / n_eps,
            "charts/episode_failure": ends["failure"] / n_eps,
            "charts/SPS": cfg.num_steps / max(t_collect, 1e-9),
            **{f"charts/{k}": v for k, v in self._open_loop().items()},
        }
