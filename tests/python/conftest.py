import matplotlib

matplotlib.use("Agg")

import pytest  # noqa: E402


@pytest.fixture(scope="session")
def paper_run(tmp_path_factory):
    """One `flexspace paper` run without its flight table (about 10-20 s; the flight table's
    designs take minutes), shared by the tests that read its report, tables and figures."""
    from flexspace import paper

    out = tmp_path_factory.mktemp("paper")
    paper.write(paper.reproduce(out, flight=None), out)
    return out
