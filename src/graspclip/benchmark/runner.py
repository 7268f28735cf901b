"""The benchmark runner: train what is missing, evaluate what is not stored, write the report.

Resumable at every level: a (method, split) cell whose record (graspclip.benchmark.records) holds
every asked template set is done and needs nothing else, not even its run directory; a training run
resumes from its checkpoint (graspclip.train), a finished one (final/ at the asked steps) is loaded,
not retrained. Runs, heads and records are keyed by their settings and the dataset's manifest hash.
So stopping and rerunning the same command continues where it stopped (on this machine or, with the
committed records, another), and a rerun with everything recorded trains and evaluates nothing
(``Benchmark.stats`` lists what an invocation did). Loops go split by split, so a partial run
already has complete rows of the tables.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Callable

import torch

from ..baselines.head_training import train_and_save_head
from ..baselines.registry import NETWORKS, Method, PredictorContext, get_method, make_predictor
from ..baselines.similarity import ClipSimilarity, ContrastiveHead
from ..baselines.tag import task_agnostic
from ..errors import GraspclipError
from ..evaluate import EVAL_SEED, evaluate
from ..models.encoders import create_encoder
from ..train.config import FINAL_DIR
from .config import BenchmarkConfig
from .defaults import SPLIT_LABELS
from .layout import Layout, trained_step
from .provenance import git_commit, manifest_sha256, record_invocation
from .records import (SECONDS_DIGITS, add_evaluation, add_training_session, hardware, now, read_record, settings_key,
                      training_summary)

CLIP_ENCODER = "clip-rn50"  # the encoder with its own image-text similarity (no head to train)
LOG_EVERY = 50  # training log rows (steps)


class Stopped(GraspclipError):
    """A training run was stopped on request (SIGINT / SIGTERM): its checkpoint and every record stay."""


def _stderr(message: str) -> None:
    print(f"graspclip benchmark: {message}", file=sys.stderr, flush=True)


class Benchmark:
    """``Benchmark(config).run()``; ``encoder_factory(name, **options)`` replaces create_encoder (tests)."""

    def __init__(self, config: BenchmarkConfig, *, encoder_factory: Callable | None = None,
                 command: str | None = None, log: Callable[[str], None] | None = None) -> None:
        self.config = config.validate()
        self.layout = Layout(Path(config.out))
        self.manifest = manifest_sha256(config.data)
        self.run_key = settings_key(config.run_settings(), self.manifest)
        self.head_key = settings_key(config.head_settings(), self.manifest)
        self.encoder_factory = encoder_factory or create_encoder
        self.command, self.log = command, log or _stderr
        self.stats: dict[str, list] = {"trained": [], "heads": [], "evaluated": []}
        self._encoders: dict[str, torch.nn.Module] = {}
        self._features: dict[str, object] = {}  # one FeatureCache per encoder: its RAM part serves every method
        self._crops: dict[str, dict] = {}  # per encoder: scene -> crop features, shared by the splits' heads
        self._clip: ClipSimilarity | None = None
        self._masks: dict[str, bool] = {}  # split -> whether its test scenes have masks
        self.device = None
        self.commit: str | None = None  # of the code this invocation runs (read once: others may commit meanwhile)
        self.ran_on: dict | None = None

    # ---- the whole run ----------------------------------------------------------------------
    def run(self) -> dict[str, Path]:
        from ..train.ddp import pick_device
        from .qualitative import write_qualitative
        from .report import write_report

        cfg = self.config
        if cfg.threads:
            torch.set_num_threads(cfg.threads)
        self.device = pick_device(cfg.device)
        self.commit, self.ran_on = git_commit(), hardware(self.device)
        record_invocation(self.layout, cfg, self.command)
        for split in cfg.splits:
            networks: dict[str, torch.nn.Module] = {}  # loaded once per split, shared by the methods on them
            for name in cfg.methods:
                method = get_method(name)
                todo = [t for t in cfg.templates if not self.stored(method.name, split, t)]
                if todo:
                    # A part-done record whose run is not here (another machine's) would mix two trainings'
                    # numbers: the run trained now is evaluated on every template set, in a new record.
                    anew = not self.finished(method.network, split)
                    model = self.network(method.network, split, networks)
                    predictor = self.predictor(method, model, split)
                    for i, templates in enumerate(cfg.templates if anew else todo):
                        self.evaluate(method, predictor, model, split, templates, new_record=anew and i == 0)
        figure = write_qualitative(self)  # before the report, which shows it when it exists
        paths = write_report(self.layout, cfg, self.manifest)
        if figure is not None:
            paths["qualitative"] = figure
        return paths

    def report(self) -> dict[str, Path]:
        """Rewrite the report from what is stored: trains, evaluates and draws nothing."""
        from .report import write_report

        return write_report(self.layout, self.config, self.manifest)

    def stored(self, method: str, split: str, templates: str) -> bool:
        record = read_record(self.layout, method, split, self.config.result_settings(), self.manifest)
        return record is not None and templates in record["evaluations"]

    def finished(self, network: str, split: str) -> bool:
        """Whether ``network``'s run on ``split`` is here and trained to the asked steps (loading it trains nothing)."""
        return (trained_step(self.layout.model_dir(network, split, self.run_key)) or 0) >= self.config.steps

    # ---- networks -----------------------------------------------------------------------------
    def encoder(self, name: str, options: dict):
        key = json.dumps([name, options], sort_keys=True)
        if key not in self._encoders:
            self._encoders[key] = self.encoder_factory(name, **options)
        return self._encoders[key]

    def network(self, name: str, split: str, loaded: dict | None = None) -> torch.nn.Module:
        """The trained network ``name`` for ``split``: trained first if its run is missing or short."""
        if loaded is not None and name in loaded:
            return loaded[name]
        cfg, net = self.config, NETWORKS[name]
        config = net.model_config(cfg.preset, cfg.encoder, cfg.encoder_options,
                                  {**cfg.model_overrides, **cfg.model_options})
        encoder = self.encoder(config.encoder, config.encoder_options)
        model_dir = self.layout.model_dir(name, split, self.run_key)
        step = trained_step(model_dir) or 0
        if step < cfg.steps and not self._train(net, config, encoder, split):
            raise Stopped(f"stopped while training {name} on the {SPLIT_LABELS[split]} split, with a checkpoint; "
                          "run the same command again to resume (the finished cells are recorded)")
        elif step > cfg.steps:  # a run is never trained back: say that its numbers are for more steps
            self.log(f"{model_dir} was trained to step {step}, beyond --steps {cfg.steps}; evaluating it as it is")
        model = net.load(model_dir, encoder).to(self.device)
        if loaded is not None:
            loaded[name] = model
        return model

    def _train(self, net, config, encoder, split: str) -> bool:
        """Train (or resume) ``net``'s run; False when it was stopped (SIGINT / SIGTERM) before its last step."""
        from ..train import TrainConfig, Trainer
        from ..train.build import open_dataset

        cfg, t0 = self.config, time.perf_counter()  # the session's time includes opening its data
        run_dir = self.layout.run_dir(net.name, split, self.run_key)
        train_cfg = TrainConfig(data=cfg.data, split=split, out=str(run_dir), preset=cfg.preset,
                                encoder=config.encoder, encoder_options=config.encoder_options or None,
                                fusion=net.fusion, model_options=cfg.model_options or None, steps=cfg.steps,
                                batch_size=cfg.batch_size, lr=cfg.lr, **cfg.schedule(), seed=cfg.seed,
                                validation=False, eval_every=0, log_every=LOG_EVERY, cache=cfg.cache,
                                device=cfg.device, threads=cfg.threads, num_workers=cfg.num_workers)
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(cfg.seed)  # the initial weights are a function of the seed, as under `graspclip train`
            model = net.build(config, encoder)
        data = task_agnostic(open_dataset(train_cfg.resolved(), model, "train")) if net.task_agnostic else None
        self.log(f"training {net.name} on the {SPLIT_LABELS[split]} split to step {cfg.steps} in {run_dir}")
        result = Trainer(train_cfg, model=model, train_data=data, validate=False, progress=cfg.progress).run()
        add_training_session(run_dir, {"from_step": result.resumed_from or 0, "to_step": result.step,
                                       "seconds": round(time.perf_counter() - t0, SECONDS_DIGITS), "hardware": self.ran_on,
                                       "git_commit": self.commit, "finished": now()})
        if result.stopped:
            return False
        self.stats["trained"].append((net.name, split))
        return True

    # ---- the image-text similarity ------------------------------------------------------------
    def similarity(self, model, split: str) -> torch.nn.Module:
        """CLIP's own with the clip-rn50 encoder; otherwise the split's contrastive head (trained if missing)."""
        cfg = self.config
        if model.config.encoder == CLIP_ENCODER:
            if self._clip is None:
                self._clip = ClipSimilarity.load(**model.config.encoder_options)
            return self._clip.to(self.device)
        head_dir = self.layout.head_dir(split, self.head_key)
        try:
            head = ContrastiveHead.load(head_dir)
        except GraspclipError:
            head = None
        if head is None or head.crop_size != cfg.crop_size:
            head = self._train_head(model, split, head_dir)
        return head.to(self.device)

    def _train_head(self, model, split: str, head_dir: Path) -> ContrastiveHead:
        from ..data.dataset import GraspDataset

        cfg = self.config
        data = GraspDataset(cfg.data, split, side="train", image_size=model.config.input_size, with_masks=True,
                            seed=cfg.seed)
        names = {c: cat.display for c, cat in data.reader.ontology.categories.items()}
        memo = self._crops.setdefault(json.dumps([model.config.encoder, model.config.encoder_options,
                                                  model.config.input_size, cfg.crop_size], sort_keys=True), {})
        self.log(f"training the image-text head on the {SPLIT_LABELS[split]} split's object crops in {head_dir}")
        head = train_and_save_head(data, model.encoder, names, head_dir, cfg.crop_size, cfg.seed, memo)
        self.stats["heads"].append(split)
        return head

    # ---- methods and their evaluation ---------------------------------------------------------
    def predictor(self, method: Method, model, split: str) -> torch.nn.Module:
        similarity = self.similarity(model, split) if method.uses_similarity else None
        return make_predictor(method, model, PredictorContext(seed=self.config.seed, similarity=similarity))

    def features(self, model):
        from ..train.cache import FeatureCache

        key = json.dumps([model.config.encoder, model.config.encoder_options, model.config.input_size], sort_keys=True)
        if key not in self._features:
            self._features[key] = FeatureCache(model, self.config.cache)
        return self._features[key]

    def test_dataset(self, method: Method, model, split: str, templates: str):
        from ..data.dataset import GraspDataset, has_masks

        if split not in self._masks:
            self._masks[split] = has_masks(self.config.data, split, "test")
        # Masks for every method (not only those that read them): the failure modes place the top-1 grasp
        # on them. Letterboxed, as graspclip eval opens it, so centre distances are in the image's pixels.
        return GraspDataset(self.config.data, split, side="test", image_size=model.config.input_size,
                            templates=templates, seed=EVAL_SEED, fit="letterbox",
                            with_masks=method.needs_masks or self._masks[split])

    def evaluate(self, method: Method, predictor, model, split: str, templates: str, new_record: bool = False) -> dict:
        cfg = self.config
        t0 = time.perf_counter()
        report = evaluate(predictor, self.test_dataset(method, model, split, templates), split, "test", templates,
                          max_samples=cfg.eval_limit, features=self.features(model), progress=cfg.progress)
        evaluation = {"report": report.to_dict(), "seconds": round(time.perf_counter() - t0, SECONDS_DIGITS),
                      "hardware": self.ran_on, "git_commit": self.commit, "finished": now()}
        run_dir = self.layout.run_dir(method.network, split, self.run_key)
        training = training_summary(run_dir, method.network, trained_step(run_dir / FINAL_DIR))
        add_evaluation(self.layout, method=method.name, split=split, network=method.network,
                       settings=cfg.result_settings(), manifest=self.manifest, dataset=str(cfg.data),
                       training=training, templates=templates, evaluation=evaluation, new=new_record)
        self.stats["evaluated"].append((method.name, split, templates))
        self.log(f"{method.name}, {SPLIT_LABELS[split]} split, {templates} templates: top-1 {report.success}, "
                 f"J@{report.top_k} {100 * report.j_at_k.rate:.1f}%")
        return evaluation


def run_benchmark(config: BenchmarkConfig, **kwargs) -> dict[str, Path]:
    """Run (or resume) the benchmark; keyword arguments go to :class:`Benchmark`. Returns the report's paths."""
    return Benchmark(config, **kwargs).run()
