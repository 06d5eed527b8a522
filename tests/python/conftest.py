import matplotlib

matplotlib.use("Agg")

import pytest  # noqa: E402


@pytest.fixture(scope="session")
def paper_run(tmp_path_factory):
    """One full `flexspace paper` run (about 10-20 s), shared by the tests that read its report,
    tables and figures."""
    from flexspace.cli import main

    out = tmp_path_factory.mktemp("paper")
    assert main(["paper", "--out", str(out), "--quiet"]) == 0
    return out
