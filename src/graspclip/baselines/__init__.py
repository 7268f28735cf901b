"""graspclip.baselines: the paper's baselines (TAG, CLIP+TAG, OG+TAG, CLIPort-S) on GraspCLIP's parts.

Each shares the encoders, decoder heads, loss and training loop with GraspCLIP (see
:mod:`.registry` for which network each method trains and how it predicts); the ablations are
GraspCLIP configurations. Every method is a module that ``graspclip.evaluate.evaluate`` accepts:
``config`` and ``encode_visual`` plus ``predict_batch(encodings, instructions, top_k)`` or
``predict_samples(batch, top_k, features=)``.
"""

from .cliport_s import CLIPortS, SemanticStream
from .clip_tag import GradCamTAG
from .crops import CropScorer, instance_boxes
from .og_tag import OGTAG
from .registry import METHODS, NETWORKS, Method, Network, PredictorContext, get_method, make_predictor
from .similarity import ClipSimilarity, ContrastiveHead, ImageTextSimilarity, grad_cam
from .tag import RandomChoice, TagMethod, task_agnostic

__all__ = ["CLIPortS", "ClipSimilarity", "ContrastiveHead", "CropScorer", "GradCamTAG", "ImageTextSimilarity",
           "METHODS", "Method", "NETWORKS", "Network", "OGTAG", "PredictorContext", "RandomChoice",
           "SemanticStream", "TagMethod", "get_method", "grad_cam", "instance_boxes", "make_predictor",
           "task_agnostic"]
