"""The two feature containers every encoder returns and every fusion block consumes.

Keeping them as small dataclasses (not tuples) lets training cache encoder outputs once and
feed them to ``GraspCLIP.forward_features`` without knowing which encoder produced them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import torch
from torch.nn.utils.rnn import pad_sequence


@dataclass
class VisualFeatures:
    """A visual feature hierarchy: ``low`` at stride 4, ``mid`` at stride 16, ``high`` at stride 32.

    Each is (B, C, H / stride, W / stride).
    """

    low: torch.Tensor
    mid: torch.Tensor
    high: torch.Tensor

    @property
    def batch_size(self) -> int:
        return self.low.shape[0]

    def to(self, *args, **kwargs) -> "VisualFeatures":
        return VisualFeatures(self.low.to(*args, **kwargs), self.mid.to(*args, **kwargs),
                              self.high.to(*args, **kwargs))

    def __getitem__(self, index) -> "VisualFeatures":
        """Rows ``index`` of the batch (an int keeps the batch dimension)."""
        index = [index] if isinstance(index, int) else index
        return VisualFeatures(self.low[index], self.mid[index], self.high[index])

    @staticmethod
    def cat(items: Sequence["VisualFeatures"]) -> "VisualFeatures":
        return VisualFeatures(torch.cat([f.low for f in items]), torch.cat([f.mid for f in items]),
                              torch.cat([f.high for f in items]))


@dataclass
class TextFeatures:
    """Language features: ``sentence`` (B, Ds), word ``tokens`` (B, T, Dt), ``mask`` (B, T) bool.

    ``mask`` is True at real tokens and False at padding; fusion passes ``~mask`` as the
    attention key-padding mask, so padded positions never contribute.
    """

    sentence: torch.Tensor
    tokens: torch.Tensor
    mask: torch.Tensor

    @property
    def batch_size(self) -> int:
        return self.sentence.shape[0]

    def to(self, *args, **kwargs) -> "TextFeatures":
        sentence = self.sentence.to(*args, **kwargs)
        # The mask stays bool whatever dtype the floats are moved to; it only follows the device.
        return TextFeatures(sentence, self.tokens.to(*args, **kwargs), self.mask.to(sentence.device))

    def rows(self) -> list["TextFeatures"]:
        """One unbatched-length item per row, with padding trimmed (what the text cache stores)."""
        out = []
        for i in range(self.batch_size):
            n = int(self.mask[i].sum())
            out.append(TextFeatures(self.sentence[i:i + 1], self.tokens[i:i + 1, :n], self.mask[i:i + 1, :n]))
        return out

    @staticmethod
    def cat(items: Sequence["TextFeatures"]) -> "TextFeatures":
        """Batch items of different token lengths, padding with zeros and ``mask`` False."""
        rows = [row for item in items for row in item.rows()]
        tokens = pad_sequence([r.tokens[0] for r in rows], batch_first=True)
        mask = pad_sequence([r.mask[0] for r in rows], batch_first=True, padding_value=False)
        return TextFeatures(torch.cat([r.sentence for r in rows]), tokens, mask)
