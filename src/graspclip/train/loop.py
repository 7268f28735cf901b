"""The training loop: cached frozen features -> ``forward_features`` -> ``loss`` -> Adam.

It trains any ``nn.Module`` with ``encode_visual`` / ``encode_text`` / ``forward_features`` /
``loss`` / ``save_pretrained`` and a ``config`` with ``input_size`` and ``map_size`` (GraspCLIP and
the baselines), on any dataset of GraspDataset items.

RUN/ after a run::

    config.json     the TrainConfig (a second invocation resumes when it matches)
    checkpoint/     the latest resumable state (see checkpoint.py)
    metrics.csv     loss parts, lr, samples/s, validation success; tb/ the same for TensorBoard
    best/           the model with the best validation success (save_pretrained format)
    final/          the model after the last step
    summary.json    steps, best validation, throughput

Exactness: every random draw of a step comes from a stream that the checkpoint restores (the
global torch / numpy / Python states) or that is a pure function of (seed, epoch, sample): the
sampler order, the dataset's instructions and augmentations, and the data loader's own generator.
Validation runs inside ``preserved_rng`` so it never shifts the training streams. So an
interrupted run that resumes reaches bit-identical weights to an uninterrupted one, given the same
device, world size and thread count (on CPU; CUDA kernels are not all deterministic). Under DDP
each rank's torch RNG is saved; numpy / Python streams are rank 0's (the data never draws from them).
"""

from __future__ import annotations

import math
import signal
import sys
import threading
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

import torch
from torch import nn
from torch.utils.data import DataLoader, Dataset

from ..fileio import write_json_atomic
from ..errors import GraspclipError
from ..evaluate import evaluate
from ..models.runtime import flushed_denormals
from . import inputs
from .build import build_model, make_optimizer, open_dataset, save_model, sparse_heads, validation_side
from .cache import FeatureCache
from .checkpoint import TrainState, find_checkpoint, load_checkpoint, save_checkpoint
from .config import BEST_DIR, CONFIG_FILE, FINAL_DIR, SUMMARY_FILE, TrainConfig
from .ddp import (DistInfo, any_rank, barrier, gather_tensor, init_distributed, mean_across_ranks,
                  shutdown_distributed, wrap_for_training)
from .distill import Teacher
from .logs import VAL_MODES, MetricsLog, progress_bar
from .rng import PER_PROCESS, capture_rng, preserved_rng, restore_rng, seed_everything
from .sampler import ResumableSampler

LOADER_STREAM = 7919  # the data loader's generator seed = seed * this + epoch (apart from other seeds)


@dataclass
class TrainResult:
    run_dir: Path
    step: int
    total_steps: int
    resumed_from: int | None
    stopped: bool  # stopped on request (signal or request_stop) before total_steps
    loss: float | None  # mean loss of the last logged window
    samples_per_s: float | None  # over this invocation's steps
    best_success: float | None
    best_step: int | None


class _Window:
    """Loss sums and throughput since the last log row."""

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self.steps, self.samples, self.loss, self.parts, self.t0 = 0, 0, 0.0, {}, time.perf_counter()

    def add(self, loss: float, parts: dict[str, float], samples: int) -> None:
        self.steps += 1
        self.samples += samples
        self.loss += loss
        for k, v in parts.items():
            self.parts[k] = self.parts.get(k, 0.0) + v

    def rate(self) -> float:
        return self.samples / max(time.perf_counter() - self.t0, 1e-9)


@dataclass
class _Session:
    """What one invocation of a run works with (the resumable part is ``state``)."""

    info: DistInfo
    run_dir: Path
    model: nn.Module
    net: nn.Module  # the model's forward_features, DDP-wrapped under torchrun
    train_ds: Dataset
    eval_ds: Dataset | None
    sampler: ResumableSampler
    steps_per_epoch: int
    total: int
    optimizer: torch.optim.Optimizer
    features: FeatureCache
    state: TrainState
    resumed: int | None
    sparse: bool = False  # the model takes grasp_pixels (angle head at grasp pixels only)
    teacher: Teacher | None = None  # --distill
    log: MetricsLog | None = None  # created at the first step, when the loss parts are known
    saved_at: int | None = None
    evaluated_at: int | None = None
    last_loss: float | None = None
    samples: int = 0  # trained by this invocation, over all ranks


class Trainer:
    """One training run. ``model`` / ``train_data`` / ``eval_data`` default to what ``config`` names.

    ``on_step(trainer, step)`` is called after every step (tests use it to interrupt);
    ``request_stop()`` (also SIGINT / SIGTERM) ends the run after the current step, with a checkpoint.
    """

    def __init__(self, config: TrainConfig, model: nn.Module | None = None, train_data: Dataset | None = None,
                 eval_data: Dataset | None = None, *, validate: bool = True, progress: bool = True,
                 on_step: Callable[["Trainer", int], None] | None = None) -> None:
        self.config = config.resolved().validate(need_data=train_data is None)
        self.model, self.train_data, self.eval_data = model, train_data, eval_data
        self.validate_enabled = validate and self.config.validation
        self.progress, self.on_step = progress, on_step
        self._stop = False

    def request_stop(self) -> None:
        self._stop = True

    def run(self) -> TrainResult:
        if self.config.threads:
            torch.set_num_threads(self.config.threads)
        info = init_distributed(self.config.device)
        previous = self._install_signal_handlers()
        try:
            with flushed_denormals():
                return self._run(info)
        finally:
            self._restore_signal_handlers(previous)
            shutdown_distributed(info)

    def _run(self, info: DistInfo) -> TrainResult:
        s = self._open(info)
        if s.state.step >= s.total and (s.run_dir / FINAL_DIR).is_dir():
            if info.is_main:
                print(f"graspclip: {s.run_dir} is already trained to step {s.state.step}", file=sys.stderr)
            return self._result(s, stopped=False, rate=None)
        t0 = time.perf_counter()
        try:
            stopped = self._train(s)
            self._finish(s, stopped)
        finally:
            if s.log is not None:
                s.log.close()
        elapsed = time.perf_counter() - t0
        result = self._result(s, stopped, s.samples / elapsed if s.samples and elapsed > 0 else None)
        if info.is_main:
            write_json_atomic(s.run_dir / SUMMARY_FILE, {**asdict(result), "run_dir": str(s.run_dir)})
        return result

    def _result(self, s: _Session, stopped: bool, rate: float | None) -> TrainResult:
        return TrainResult(s.run_dir, s.state.step, s.total, s.resumed, stopped, s.last_loss, rate,
                           s.state.best_success, s.state.best_step)

    # ---- set-up ---------------------------------------------------------------------------
    def _open(self, info: DistInfo) -> _Session:
        cfg = self.config
        run_dir = Path(cfg.out)
        self._prepare_run_dir(run_dir, info)
        seed_everything(cfg.seed)  # identical initial weights on every rank
        model = self.model if self.model is not None else build_model(cfg)
        model.to(info.device).train()
        seed_everything(cfg.seed + info.rank)  # per-rank streams; rank 0 of one process == seed
        train_ds = self.train_data if self.train_data is not None else open_dataset(cfg, model, "train")
        if len(train_ds) == 0:
            raise GraspclipError(f"the {cfg.split} split has no training samples in {cfg.data}")
        eval_ds = self.eval_data
        if eval_ds is None and self.validate_enabled and cfg.data:
            eval_ds = open_dataset(cfg, model, validation_side(cfg))
        if not self.validate_enabled or (eval_ds is not None and len(eval_ds) == 0):
            eval_ds = None
        sampler = ResumableSampler(len(train_ds), seed=cfg.seed, rank=info.rank, world_size=info.world_size)
        steps_per_epoch = math.ceil(sampler.per_rank / cfg.batch_size)
        optimizer = make_optimizer(cfg, model)
        features = FeatureCache(model, cfg.cache, cache_visual=cfg.use_cache and not cfg.augment,
                                cache_text=cfg.use_cache)
        state, resumed = self._resume(run_dir, model, optimizer, info)
        return _Session(info, run_dir, model, wrap_for_training(model, info), train_ds, eval_ds, sampler,
                        steps_per_epoch, cfg.total_steps(steps_per_epoch), optimizer, features, state, resumed,
                        sparse=sparse_heads(model), saved_at=resumed, evaluated_at=resumed,
                        teacher=Teacher.load(cfg.distill, model, cfg.distill_weight, cfg.distill_quality_weight)
                        if cfg.distill else None)

    def _prepare_run_dir(self, run_dir: Path, info: DistInfo) -> None:
        """Refuse a run directory that holds another experiment; write (or refresh) config.json."""
        cfg = self.config
        path = run_dir / CONFIG_FILE
        if path.is_file():
            saved = TrainConfig.load_run(path)
            moved = inputs.moved_fields(run_dir, cfg, saved)  # same data / init under another path
            problems = cfg.resume_mismatches(saved, same_content=frozenset(moved))
            problems += inputs.changed_fields(run_dir, cfg)
            if problems:
                raise GraspclipError(f"{run_dir} holds a run with a different config, so it cannot be resumed "
                                     f"({'; '.join(problems)}); use a new --out or the run's own options")
        elif run_dir.is_dir() and any(run_dir.iterdir()):
            raise GraspclipError(f"{run_dir} exists, is not empty and is not a graspclip run (no {CONFIG_FILE}); "
                                 "choose a new --out")
        barrier(info)  # every rank has checked before rank 0 writes
        if info.is_main:
            run_dir.mkdir(parents=True, exist_ok=True)
            write_json_atomic(path, cfg.to_dict())
            inputs.write(run_dir, cfg)
        barrier(info)

    @staticmethod
    def _resume(run_dir: Path, model: nn.Module, optimizer, info: DistInfo) -> tuple[TrainState, int | None]:
        """The checkpoint's state (weights, optimizer and RNG restored in place), or a fresh state."""
        ckpt = find_checkpoint(run_dir)
        if ckpt is None:
            return TrainState(world_size=info.world_size), None
        state, (tensors, scalars) = load_checkpoint(ckpt, model, optimizer)
        if state.world_size != info.world_size:
            raise GraspclipError(f"{run_dir} was trained with {state.world_size} processes; resume it with the "
                                 f"same number (now {info.world_size}), or the sample order changes")
        own = {name: tensors[f"{name}.rank{info.rank}"] for name in PER_PROCESS if f"{name}.rank{info.rank}" in tensors}
        restore_rng({**tensors, **own}, scalars)
        return state, state.step

    def _loader(self, dataset: Dataset, sampler: ResumableSampler, epoch: int) -> DataLoader:
        from ..data.dataset import collate_grasp_batch

        # An explicit generator: otherwise creating the iterator draws from the global torch RNG,
        # at a different moment in a resumed run than in an uninterrupted one.
        g = torch.Generator().manual_seed(self.config.seed * LOADER_STREAM + epoch)
        return DataLoader(dataset, batch_size=self.config.batch_size, sampler=sampler,
                          collate_fn=collate_grasp_batch, num_workers=self.config.num_workers, generator=g)

    # ---- the loop -------------------------------------------------------------------------
    def _train(self, s: _Session) -> bool:
        """Steps until ``s.total``; True when stopped on request before that."""
        cfg, state = self.config, s.state
        bar = progress_bar(s.total, state.step, enabled=s.info.is_main and self.progress)
        window, first = _Window(), state.step + 1
        try:
            while state.step < s.total:
                s.sampler.set_epoch(state.epoch, start=state.epoch_batches * cfg.batch_size)
                if hasattr(s.train_ds, "set_epoch"):
                    s.train_ds.set_epoch(state.epoch)
                for batch in self._loader(s.train_ds, s.sampler, state.epoch):
                    self._train_step(s, batch, window)
                    bar.update(1)
                    step = state.step
                    if step == first or step % max(cfg.log_every, 1) == 0 or step == s.total:
                        s.last_loss = self._log_window(s, window, bar)
                    if s.eval_ds is not None and cfg.eval_every and step % cfg.eval_every == 0:
                        self._validate(s)
                    if cfg.checkpoint_every and step % cfg.checkpoint_every == 0:
                        self._checkpoint(s)
                    if self.on_step is not None:
                        self.on_step(self, step)
                    if any_rank(self._stop, s.info) and step < s.total:
                        return True
                    if step >= s.total:
                        break
        finally:
            bar.close()
        return False

    def _train_step(self, s: _Session, batch: dict, window: _Window) -> None:
        visual = s.features.visual(batch["image"])
        text = s.features.text(batch["instruction"])
        targets = {k: v.to(s.info.device, non_blocking=True) for k, v in batch["maps"].items()}
        grasp_pixels = targets["quality"][:, 0] > 0 if s.sparse else None
        for group in s.optimizer.param_groups:
            group["lr"] = self.config.lr * group.get("lr_scale", 1.0) * self.config.lr_factor(s.state.step)
        outputs = s.net(visual, text, grasp_pixels)
        total, parts = s.model.loss(outputs, targets)
        if s.teacher is not None:
            distilled = s.teacher.loss(s.model, outputs, s.teacher.targets(visual, text, grasp_pixels))
            total, parts = total + distilled, {**parts, "distill": distilled.detach()}
        loss = float(total.detach())
        if not math.isfinite(loss):
            raise GraspclipError(f"the loss is {loss} at step {s.state.step + 1}; the last checkpoint holds the "
                                 "weights before it (try a lower --lr)")
        s.optimizer.zero_grad(set_to_none=True)
        total.backward()
        s.optimizer.step()

        state = s.state
        state.step += 1
        state.epoch_batches += 1
        if state.epoch_batches == s.steps_per_epoch:  # the state always names the next batch
            state.epoch, state.epoch_batches = state.epoch + 1, 0
        n = len(batch["instruction"]) * s.info.world_size
        s.samples += n
        window.add(loss, {k: float(v) for k, v in parts.items()}, n)
        if s.log is None:
            s.log = MetricsLog(s.run_dir, sorted(parts), s.resumed, enabled=s.info.is_main)

    def _finish(self, s: _Session, stopped: bool) -> None:
        if not stopped and s.eval_ds is not None and s.evaluated_at != s.state.step:
            self._validate(s)
            s.saved_at = None  # the checkpoint must learn the new best
        if s.saved_at != s.state.step:
            self._checkpoint(s)
        if stopped:
            if s.info.is_main:
                print(f"graspclip: stopped at step {s.state.step} with a checkpoint; run the same command "
                      "again to resume", file=sys.stderr)
            return
        if s.info.is_main:
            save_model(s.model, s.run_dir / FINAL_DIR, {"step": s.state.step, "config": self.config.to_dict()})
        barrier(s.info)

    # ---- logging, validation, checkpoints ---------------------------------------------------
    def _log_window(self, s: _Session, window: _Window, bar) -> float:
        names = sorted(window.parts)
        means = mean_across_ranks([window.loss / window.steps] + [window.parts[n] / window.steps for n in names],
                                  s.info)
        rate = window.rate()
        epoch = s.state.epoch + s.state.epoch_batches / s.steps_per_epoch
        s.log.log(s.state.step, {"epoch": round(epoch, 4), "lr": s.optimizer.param_groups[0]["lr"],
                                 "samples_per_s": rate, "loss": means[0],
                                 **{f"loss_{n}": m for n, m in zip(names, means[1:])}})
        bar.set_postfix(loss=f"{means[0]:.4f}", samples_per_s=f"{rate:.1f}")
        window.reset()
        return means[0]

    def _validate(self, s: _Session) -> None:
        """Rank 0 evaluates on the validation side (the others wait); a new best is saved to RUN/best."""
        state = s.state
        if s.info.is_main:
            with preserved_rng():
                report = evaluate(s.model, s.eval_ds, self.config.split, getattr(s.eval_ds, "side", "test"),
                                  max_samples=self.config.eval_samples, features=s.features)
            if s.log is not None:  # None only when a finished run is resumed just to finalise it
                modes = report.failures
                shares = {f"val_{m}": modes.share(m) for m in VAL_MODES} if modes is not None else {}
                s.log.log(state.step, {"val_success": report.success.rate, "val_ci_low": report.success.ci_low,
                                       "val_ci_high": report.success.ci_high, "val_j_at_k": report.j_at_k.rate,
                                       "val_n": report.n, **shares})
            if report.n and (state.best_success is None or report.success.rate > state.best_success):
                state.best_success, state.best_step = report.success.rate, state.step
                save_model(s.model, s.run_dir / BEST_DIR, {"step": state.step, "validation": report.to_dict(),
                                                           "config": self.config.to_dict()})
        s.evaluated_at = state.step
        barrier(s.info)

    def _checkpoint(self, s: _Session) -> None:
        tensors, scalars = capture_rng()
        for name in PER_PROCESS:  # collective: every rank sends its own streams to rank 0
            if name in tensors:
                for r, t in enumerate(gather_tensor(tensors.pop(name), s.info)):
                    tensors[f"{name}.rank{r}"] = t
        if s.info.is_main:
            save_checkpoint(s.run_dir, s.model, s.optimizer, s.state, (tensors, scalars), self.config.to_dict())
        s.saved_at = s.state.step
        barrier(s.info)

    # ---- signals --------------------------------------------------------------------------
    def _install_signal_handlers(self):
        """First SIGINT / SIGTERM: finish the step, checkpoint, stop. A second one: stop now."""
        if threading.current_thread() is not threading.main_thread():
            return None
        previous = {}

        def handler(signum, frame):
            if self._stop:
                signal.signal(signum, previous.get(signum) or signal.SIG_DFL)
                raise KeyboardInterrupt
            self._stop = True
            print("\ngraspclip: stopping after this step (again to abort without a checkpoint)", file=sys.stderr)

        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, handler)
        return previous

    @staticmethod
    def _restore_signal_handlers(previous) -> None:
        for sig, h in (previous or {}).items():
            signal.signal(sig, h)


def train(config: TrainConfig, **kwargs) -> TrainResult:
    """Train (or resume) the run ``config.out``; keyword arguments go to :class:`Trainer`."""
    return Trainer(config, **kwargs).run()
