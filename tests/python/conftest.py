import matplotlib

matplotlib.use("Agg")

import pytest  # noqa: E402
from flexspace import parallel  # noqa: E402

# As the command-line tool and its worker processes run: the designs' small matrices on one
# BLAS thread (threads only add synchronisation there, and a loaded machine multiplies it).
parallel.single_threaded_blas()


@pytest.fixture(scope="session")
def paper_run(tmp_path_factory):
    """One `flexspace paper` run without its flight table (about 10-20 s; the flight table's
    designs take minutes), shared by the tests that read its report, tables and figures."""
    from flexspace import paper

    out = tmp_path_factory.mktemp("paper")
    paper.write(paper.reproduce(out, flight=None), out)
    return out
