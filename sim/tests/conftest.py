"""pytest configuration of the model tests: the Hypothesis profiles.

"ci", the default: derandomized, so every run draws the same examples and `make test` passes or
fails on the code alone. "explore" (HYPOTHESIS_PROFILE=explore): fresh random draws on every
run, to hunt for new counterexamples; one it finds becomes an explicit test case (as the
subnormal PCPA measurement of test_subnormal_measurements_keep_their_shape did)."""

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, database=None)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
