"""Hypothesis profiles. The default run (CI, `python -m pytest`) is derandomized: the property tests draw the same
examples on every machine, so a submission passes or fails on its code, not on the draw (a random draw once found a
fold line grazing a garment cut by the image border). To explore new examples:
``HYPOTHESIS_PROFILE=explore python -m pytest``."""

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
settings.register_profile("explore", derandomize=False, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
