"""The optimizer of a run: decoupled weight decay by default, --reinit, and its own learning rate.

Why it matters (docs/training.md, Study 22): FAG's branches start gated off (alpha = 0), so at first
their weights get no gradient from the loss; torch's Adam adds the weight decay to the gradient and
then divides by its own running scale, so in such a weight the decay alone moves it ~lr per step
towards 0. Every model trained with it ended with FAG's weights at exactly 0 and its gates at ~1e-5.
"""

from __future__ import annotations

import json

import pytest
import torch
from torch import nn

from graspclip.errors import GraspclipError
from graspclip.train import TrainConfig, Trainer
from graspclip.train.build import make_optimizer, reinitialise
from graspclip.train.config import CONFIG_FILE
from helpers.train import FakeGraspDataset, single_thread, tiny_model

FAG = "fusion.fine.grounding"


@pytest.fixture(autouse=True)
def _one_thread():
    with single_thread():
        yield


class GatedOff(nn.Module):
    """A live layer beside a branch that the loss cannot reach (its gate is held at 0)."""

    def __init__(self):
        super().__init__()
        self.live = nn.Linear(4, 4)
        self.branch = nn.Linear(4, 4)
        self.register_buffer("gate", torch.zeros(()))

    def forward(self, x):
        return self.live(x) + self.gate * self.branch(x)

    def trainable_parameters(self):
        return list(self.parameters())


def branch_norm_after(optimizer: str, steps: int = 600) -> tuple[float, float]:
    torch.manual_seed(0)
    model = GatedOff()
    before = float(model.branch.weight.detach().norm())
    opt = make_optimizer(TrainConfig(out="unused", optimizer=optimizer, lr=1e-3, weight_decay=1e-4), model)
    x, y = torch.randn(16, 4), torch.randn(16, 4)
    for _ in range(steps):
        opt.zero_grad()
        nn.functional.mse_loss(model(x), y).backward()
        opt.step()
    return before, float(model.branch.weight.detach().norm())


def test_coupled_decay_pulls_an_unreached_branch_to_zero_and_the_default_does_not():
    before, adam = branch_norm_after("adam")
    _, adamw = branch_norm_after("adamw")
    assert adam < 0.2 * before  # ~1e-3 a step (less as v lags behind the shrinking w) on weights <= 0.5
    assert adamw == pytest.approx(before, rel=1e-3)  # decoupled: *(1 - 1e-7) per step
    assert TrainConfig(out="x").optimizer == "adamw"
    assert isinstance(make_optimizer(TrainConfig(out="x"), GatedOff()), torch.optim.AdamW)
    assert type(make_optimizer(TrainConfig(out="x", optimizer="adam"), GatedOff())) is torch.optim.Adam


def test_reinit_gives_fresh_seeded_weights_to_the_named_module_only():
    model = tiny_model(seed=0)
    fag = model.get_submodule(FAG)
    with torch.no_grad():  # what Adam's coupled decay left of it in the shipped model
        for p in fag.parameters():
            p.zero_()
    others = {k: v.clone() for k, v in model.state_dict().items() if not k.startswith(FAG)}
    torch.manual_seed(7)
    reinitialise(model, (FAG,))
    assert fag.gates() == {"sa": 0.0, "ca": 0.0, "ffn": 0.0}  # the block starts as the identity again
    assert fag.self_attn.q.weight.abs().sum().item() > 0 and fag.norm_sa.weight.mean().item() == 1.0
    assert all(torch.equal(v, model.state_dict()[k]) for k, v in others.items())
    again = tiny_model(seed=1)
    torch.manual_seed(7)
    reinitialise(again, (FAG,))
    assert torch.equal(again.get_submodule(FAG).ffn[0].weight, fag.ffn[0].weight)  # under the run's seed


def test_reinit_refuses_unknown_and_frozen_modules():
    model = tiny_model(seed=0)
    with pytest.raises(GraspclipError, match="no such module"):
        reinitialise(model, ("fusion.fine.nothing",))
    with pytest.raises(GraspclipError, match="frozen"):
        reinitialise(model, ("encoder",))
    with pytest.raises(GraspclipError, match="--init"):
        TrainConfig(data="d", out="o", reinit=(FAG,)).validate(need_data=False)
    with pytest.raises(GraspclipError, match="--reinit"):
        TrainConfig(data="d", out="o", init="m", reinit_lr_scale=10).validate(need_data=False)


def test_the_reinit_modules_learn_at_their_own_rate(tmp_path):
    """Adam's first step moves every parameter with a gradient by exactly its group's rate."""
    model = tiny_model(seed=0)
    before = {k: v.clone() for k, v in model.state_dict().items()}
    lr, scale = 1e-3, 10.0
    cfg = TrainConfig(out=str(tmp_path / "run"), init="unused: the model is given", reinit=(FAG,),
                      reinit_lr_scale=scale, lr=lr, steps=1, batch_size=2, cache=str(tmp_path / "cache"),
                      checkpoint_every=0, validation=False)
    Trainer(cfg, model=model, train_data=FakeGraspDataset(2, model=model), validate=False, progress=False).run()
    moved = {k: float((model.state_dict()[k] - v).abs().max()) for k, v in before.items()}
    assert moved[f"{FAG}.alpha_sa"] == pytest.approx(lr * scale, rel=1e-3)  # the gate: a gradient at 0
    assert moved["decoder.quality.weight"] == pytest.approx(lr, rel=1e-3)


def test_a_run_from_before_the_optimizer_option_resumes_with_adam(tmp_path):
    """Its config.json has no "optimizer": it trained with torch's Adam, so it goes on with it."""
    run_dir = tmp_path / "old"
    cfg = TrainConfig(out=str(run_dir), optimizer="adam", steps=2, batch_size=2, cache=str(tmp_path / "c"),
                      checkpoint_every=2, validation=False)
    model = tiny_model(seed=0)
    Trainer(cfg, model=model, train_data=FakeGraspDataset(4, model=model), validate=False, progress=False).run()
    saved = json.loads((run_dir / CONFIG_FILE).read_text())
    del saved["optimizer"]
    (run_dir / CONFIG_FILE).write_text(json.dumps(saved))
    resumed = TrainConfig.load_run(run_dir / CONFIG_FILE)
    assert resumed.optimizer == "adam" and resumed.resume_mismatches(cfg.resolved()) == []
    assert TrainConfig.load(run_dir / CONFIG_FILE).optimizer == "adamw"  # a user's file: today's default
    resumed.steps = 4
    result = Trainer(resumed, model=tiny_model(seed=0), train_data=FakeGraspDataset(4, model=model),
                     validate=False, progress=False).run()
    assert result.resumed_from == 2 and result.step == 4
