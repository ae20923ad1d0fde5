"""The reference rig's Python reference, built once per test process (golden-vector tests)."""

from functools import cache

from pamgen.verify.golden import Oracle
from tests.support.sil_support import reference_params

reference_oracle = cache(lambda: Oracle(reference_params()))
