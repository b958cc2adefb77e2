"""Suite-wide test settings.

Hypothesis runs derandomized under ``make test`` (the profile ``ci``, the default): every
run draws the same examples, so the suite's verdict depends on the code alone and a red run
is reproducible. ``make fuzz`` selects the profile ``fuzz``: fresh random examples and many
more of them, to look for new failures; anything it finds is fixed and pinned as a named
example in the test it came from.
"""

from __future__ import annotations

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
settings.register_profile("fuzz", derandomize=False, print_blob=True, max_examples=1000)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
