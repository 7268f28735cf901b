"""Training the contrastive image-text head on object crops and their category names.

The crops are every visible object of every *training* scene of one split (so the category split's
held-out categories are never seen), cut from the image at the model's input size exactly as OG+TAG
cuts them at test time. Each crop's ``high`` map, average-pooled, is computed once; the head is then
trained CLIP-style: the softmax over all training categories' name embeddings of the crop's scaled
cosine similarities, cross-entropy to its own category.

HEAD/ after training: head.safetensors, head.json (sizes), training.json (crops, categories, accuracy).
"""

from __future__ import annotations

from pathlib import Path

import torch
import torch.nn.functional as F

from ..errors import GraspclipError
from ..fileio import write_json_atomic
from .crops import CropScorer, instance_boxes
from .similarity import ContrastiveHead

HEAD_EPOCHS = 40  # over pooled vectors: seconds in all; the loss has flattened by then
HEAD_BATCH_SIZE = 64
HEAD_LR = 1e-3
HEAD_WEIGHT_DECAY = 1e-4
TRAINING_FILE = "training.json"


def collect_crops(dataset, scorer: CropScorer, memo: dict | None = None) -> tuple[torch.Tensor, list[str]]:
    """(N, C) pooled ``high`` features of every object crop in ``dataset``'s scenes, and their categories.

    ``dataset`` is a GraspDataset with masks at the model's input size; ``memo`` (scene -> [(object,
    features)], for one encoder and input size) lets several splits share the scenes they have in common.
    """
    memo = {} if memo is None else memo
    first_item = {}
    for i, s in enumerate(dataset.items):
        first_item.setdefault(s["scene"], i)
    pooled, labels = [], []
    for scene, i in sorted(first_item.items()):
        if scene not in memo:
            item = dataset[i]
            boxes = instance_boxes(item["instance"].numpy())
            feats = scorer.high(scorer.crops(item["image"], [b for _, b in boxes])).mean(dim=(2, 3)).cpu() \
                if boxes else []
            memo[scene] = [(obj, f) for (obj, _), f in zip(boxes, feats)]
        objects = dataset.reader.annotations[scene]["objects"]
        for obj, f in memo[scene]:
            pooled.append(f)
            labels.append(objects[obj]["category"])
    if not pooled:
        raise GraspclipError(f"no visible objects in the {dataset.split} split's training scenes to train the "
                             "image-text head on")
    return torch.stack(pooled), labels


def train_head(pooled: torch.Tensor, labels: list[str], names: dict[str, str], encoder, crop_size: int,
               seed: int = 0, epochs: int = HEAD_EPOCHS) -> tuple[ContrastiveHead, dict]:
    """A ContrastiveHead fitted to (crop features, category); ``names`` maps categories to display names."""
    categories = sorted(set(labels))
    target = torch.tensor([categories.index(c) for c in labels])
    with torch.no_grad():
        text = encoder.encode_text([names[c] for c in categories])
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        head = ContrastiveHead(pooled.shape[1], text.sentence.shape[1], crop_size)
        order = torch.Generator().manual_seed(seed)
        optimizer = torch.optim.Adam(head.parameters(), lr=HEAD_LR, weight_decay=HEAD_WEIGHT_DECAY)
        head.train()
        for _ in range(epochs):
            for batch in torch.randperm(len(target), generator=order).split(HEAD_BATCH_SIZE):
                logits = head.logit_scale.exp() * head.pooled_embedding(pooled[batch]) @ head.text_embedding(text).T
                loss = F.cross_entropy(logits, target[batch])
                optimizer.zero_grad(set_to_none=True)
                loss.backward()
                optimizer.step()
    head.eval()
    with torch.no_grad():
        guess = (head.pooled_embedding(pooled) @ head.text_embedding(text).T).argmax(1)
        accuracy = float(guess.eq(target).float().mean())
    info = {"crops": len(labels), "categories": categories, "epochs": epochs, "seed": seed,
            "train_accuracy": accuracy, "final_loss": float(loss.detach())}
    return head, info


def train_and_save_head(dataset, encoder, names: dict[str, str], directory, crop_size: int, seed: int = 0,
                        memo: dict | None = None) -> ContrastiveHead:
    """Collect the crops of ``dataset`` (training side), fit the head and save it into ``directory``."""
    from ..train.checkpoint import fresh_directory, replace_directory

    directory = Path(directory)
    probe = ContrastiveHead(1, 1, crop_size)  # only its crop size matters to the scorer
    pooled, labels = collect_crops(dataset, CropScorer(encoder, probe), memo)
    head, info = train_head(pooled, labels, names, encoder, crop_size, seed)
    tmp = fresh_directory(directory.with_name(directory.name + ".tmp"))
    head.save(tmp)
    write_json_atomic(tmp / TRAINING_FILE, {**info, "split": dataset.split})
    replace_directory(tmp, directory)
    return head
