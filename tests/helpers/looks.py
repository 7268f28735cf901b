"""A second look that certainly reorders a model's top 3 on one image, for tests of what carries it."""

from __future__ import annotations

import numpy as np


def reordering_look(model, image: np.ndarray, instruction: str):
    """A ``SecondLook`` for ``model`` under which the third of its top 3 on (image, instruction) looks
    like the one category every sentence asks for, and the first two like the others."""
    import torch

    from graspclip.models.second_look import SecondLook, SecondLookConfig, crop_features, feature_dim

    look = SecondLook(SecondLookConfig(categories=["a", "b", "c"], top_k=3, alpha=0.1, beta=5.0),
                      feature_dim(model.encoder.channels), model.encoder.sentence_dim).eval()
    top = model.predict(image, instruction, top_k=3)
    feats = crop_features(model, image, np.array([[g.x, g.y] for g in top], np.float32), 128, 224)
    with torch.no_grad():
        look.feature_mean.copy_(feats.mean(0))
        look.feature_std.copy_(feats.std(0).clamp(min=0.5))  # no channel blown up: float noise stays small
        z = ((feats - look.feature_mean) / look.feature_std)[[2, 0, 1]]
        look.classify.weight.copy_(10 * z / z.square().sum(1, keepdim=True))  # logits of about 10, not 700
        look.classify.bias.zero_()
        look.want.weight.zero_()
        look.want.bias.copy_(torch.tensor([8.0, -8.0, -8.0]))
    return look
