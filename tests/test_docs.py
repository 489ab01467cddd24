"""The docs stay walkable: a short README, no citation of files outside the repository,
and every source path the docs name exists."""
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: the design notes that are not in the repository (spelled so this file does not match)
OUTSIDE = "DESIGN" + ".md"
def test_readme_is_short():
    assert len((ROOT / "README.md").read_text(encoding="utf-8").splitlines()) <= 150


def test_nothing_cites_the_design_notes_outside_the_repository():
    offenders = [str(p.relative_to(ROOT)) for folder in ("lbganim", "tests", "docs")
                 for p in (ROOT / folder).rglob("*") if p.suffix in (".py", ".md", ".toml")
                 and OUTSIDE in p.read_text(encoding="utf-8", errors="replace")]
    offenders += ["README.md"] if OUTSIDE in (ROOT / "README.md").read_text(encoding="utf-8") else []
    assert not offenders, offenders


def test_source_paths_named_in_the_docs_exist():
    missing = []
    for md in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        text = md.read_text(encoding="utf-8")
        for path in re.findall(r"\b((?:lbganim|tests|configs|samples)/[\w./-]*\w)", text):
            if not (ROOT / path).exists():
                missing.append(f"{md.name}: {path}")
    assert not missing, missing
