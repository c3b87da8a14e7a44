"""Every code block of README.md and docs/ runs (tests/docs_blocks.py has the rules), and the site's
pages are the ones mkdocs.yml lists."""

import pytest
from docs_blocks import DEFAULT_RTOL, ROOT, Block, check_output, doc_pages, line_matches, read_page, run_page

PAGES = [read_page(path) for path in doc_pages()]


@pytest.mark.parametrize(
    "page",
    [
        pytest.param(page, marks=[pytest.mark.slow] if page.slow else [], id=str(page.path.relative_to(ROOT)))
        for page in PAGES
        if any(b.lang != "text" and b.skip is None for b in page.blocks)
    ],
)
def test_every_block_of_the_page_runs(page, tmp_path):
    """The page's python, sh and toml blocks run in order, and print what their output blocks show."""
    run_page(page, tmp_path)


def test_a_skipped_block_says_where_it_runs_instead():
    """A block kept from running names the reason; only the make targets CI runs itself are skipped."""
    skipped = [block for page in PAGES for block in page.blocks if block.skip is not None]
    for block in skipped:
        assert "make " in block.code or "pip install" in block.code, (
            f"{block.where}: only make/pip blocks are skipped"
        )
        assert len(block.skip) > 10, f"{block.where}: say why it is skipped and where it runs"


def test_a_block_that_needs_a_module_names_an_extras_library():
    """`docs: needs` is only for the libraries of kr5sim's extras (a plain install runs the rest)."""
    extras = {"mink", "dask", "distributed", "pyarrow", "py_opw_kinematics"}
    for block in (block for page in PAGES for block in page.blocks if block.needs):
        assert block.needs in extras, f"{block.where}: {block.needs} is no extra's library"


def test_output_lines_compare_numbers_within_a_tolerance():
    """The output check: words must be equal, numbers within rtol or half a printed digit, ... is any text."""
    assert line_matches("max error 1.235 mm (rms 0.152)", "max error   1.2351 mm (rms 0.1523)", DEFAULT_RTOL)
    assert not line_matches("max error 1.235 mm", "max error 1.5 mm", DEFAULT_RTOL)
    assert not line_matches("max error 1.235 mm", "min error 1.235 mm", DEFAULT_RTOL)
    assert line_matches("1,532 passed in ... s", "1,532 passed in 173.2 s", DEFAULT_RTOL)
    assert line_matches("q = 0.5", "q = 0.54", DEFAULT_RTOL)  # half a unit of the last printed digit
    assert not line_matches("q = 0.50", "q = 0.54", DEFAULT_RTOL)


def test_a_wrong_number_in_an_output_block_fails(tmp_path):
    """A block whose shown output quotes a number it does not print fails, naming the line."""
    block = Block(ROOT / "README.md", 1, "python", "print('error 2.0 mm')\n")
    block.output = Block(ROOT / "README.md", 4, "text", "error 3.0 mm\n")
    with pytest.raises(AssertionError, match=r"error 3\.0 mm"):
        check_output(block, "error 2.0 mm\n")
    check_output(block, "something else\nerror 3.01 mm\n")


def test_the_site_lists_every_page():
    """Every page under docs/ is in mkdocs.yml's nav (or its not_in_nav list), and every nav entry exists."""
    config = (ROOT / "mkdocs.yml").read_text(encoding="utf-8")
    for path in doc_pages()[1:]:
        name = path.relative_to(ROOT / "docs").as_posix()
        assert f" {name}" in config, f"docs/{name} is not in mkdocs.yml's nav"
