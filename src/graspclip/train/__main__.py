"""``python -m graspclip.train ARGS`` == ``graspclip train ARGS``; the form torchrun launches:

    torchrun --nproc_per_node 2 -m graspclip.train --data DATA --split scene --out RUN
"""

import sys

from ..cli import main

if __name__ == "__main__":
    sys.exit(main(["train", *sys.argv[1:]]))
