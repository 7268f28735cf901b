"""The benchmark's methods by name, in the report's order: Table I, then Table III; and which of a
run's model options (graspclip.train.config.MODEL_OPTIONS) every method's network takes.

Torch-free, so that ``graspclip benchmark --help`` lists them; :mod:`.registry` defines each method
and refuses to load when its methods are not these, in this order, or when these options do not
split MODEL_OPTIONS.
"""

METHOD_NAMES = ("graspclip", "tag", "clip+tag", "og+tag", "cliport-s", "cog-only", "fag-only", "fag-cog",
                "random-encoders")

# Loss options every network takes alike: the seven networks are GraspCLIP, or CLIPortS (GraspCLIP's
# decoder, heads and grasp_loss around another fusion), so these weigh or shape the same loss terms.
SHARED_MODEL_OPTIONS = ("beta", "gamma", "angle_pos_weight", "angle_label_sigma", "rank_weight")
# The others, and why the benchmark refuses them: each would train some networks differently from the rest.
_TUNES_ENCODER = ("it trains part of the visual encoder, which every method of the paper keeps frozen; the "
                  "benchmark compares the methods on the same frozen features")
UNSHARED_MODEL_OPTIONS = {
    "target_weight": "it adds an auxiliary target-part head that no method of the paper has, trained on the "
                     "task's target parts, which TAG's task-agnostic target does not have",
    "object_weight": "it adds an object head on Task-Oriented Fusion's coarse stage, which CLIPort-S replaces "
                     "(its network would silently train without it) and which TAG's language-free fusion lacks",
    "category_weight": "it adds a category head on Task-Oriented Fusion's /32 map, which CLIPort-S replaces "
                       "(its network would silently train without it), trained on labels no method of the paper has",
    "category_level": "it places the category head (category_weight), which the benchmark refuses",
    "ground_skip": "it adds a sentence gate to COG's skip, which CLIPort-S's semantic stream has no place for "
                   "and TAG's language-free fusion has no sentence to drive",
    "mid_fag": "it adds a FAG block to Task-Oriented Fusion's coarse stage, which CLIPort-S replaces and "
               "TAG's language-free fusion has no words to drive",
    "tune_high": _TUNES_ENCODER,
    "tune_mid": _TUNES_ENCODER,
    "decoding": "it resets a saved (--init) model's decoding to the preset's; the benchmark trains fresh "
                "models, which decode as the preset does",
    "input_size": "the benchmark's input size is its --preset's, the same for every method; the option "
                  "re-sizes one (--init) network",
}
