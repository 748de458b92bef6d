import os

# One BLAS thread per test process, set before numpy is first imported (matplotlib below imports it;
# nothing imports it before this file, in the xdist workers either): under ``pytest -n 2`` on 2 cores
# two workers with a multi-threaded OpenBLAS each oversubscribe the cores, and OpenBLAS's spinning
# threads made small eigenvalue problems 10 to 40 times slower (tests/test_analysis.py's spectral
# checks: 26 s instead of 0.6 s).  An explicit setting in the environment is kept.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
import sys
import warnings
from pathlib import Path

import matplotlib
import pytest
from hypothesis import settings as hypothesis_settings

matplotlib.use("Agg")

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

warnings.filterwarnings("ignore", message="Badly conditioned filter coefficients")

# Property tests: the same examples on every run by default (a CI result does not depend on
# chance, and no example database replays a working copy's history); SYNTH_HYPOTHESIS=explore
# draws fresh examples, to hunt for new failures (commit each one found as a named test).
hypothesis_settings.register_profile("deterministic", derandomize=True, database=None)
hypothesis_settings.register_profile("explore", derandomize=False)
hypothesis_settings.load_profile(os.environ.get("SYNTH_HYPOTHESIS", "deterministic"))


def pytest_collection_modifyitems(config, items):
    """Run the tests marked ``slow`` first (stable order otherwise).

    Under ``-n 2`` the last long test decides the wall time: started first,
    the long tests overlap with each other and the short ones fill the gaps.
    """
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)


@pytest.fixture(scope="session", autouse=True)
def _shared_memo_across_workers(tmp_path_factory, request):
    """Under pytest-xdist, :mod:`shared_memo` shares its values through the run's base temporary directory
    (the limits tests' ceilings, a few designs, the design engine's ceilings and reduced seeds)."""
    import shared_memo
    from design_memo import share_reduction_seeds
    from limits_memo import share_design_ceilings

    if hasattr(request.config, "workerinput") and not os.environ.get("SYNTH_TEST_SHARED_MEMO"):
        shared_memo.set_directory(tmp_path_factory.getbasetemp().parent / "shared-memo")
    share_design_ceilings()  # the design engine's ceilings and reduced seeds through the same memo
    share_reduction_seeds()
    yield
