"""Suite-wide settings: property tests draw the same examples on every run (a CI run on a
fresh clone reproduces the last one; `HYPOTHESIS_PROFILE=explore` draws new examples)."""

import os

from hypothesis import settings

settings.register_profile("repro", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "repro"))
