"""Where committed artifacts live."""

from __future__ import annotations

from pathlib import Path


def project_root() -> Path:
    """The checkout (editable install) if the package sits in one, else the working directory."""
    here = Path(__file__).resolve().parent.parent
    return here if (here / "pyproject.toml").is_file() else Path.cwd()


def verify_dir() -> Path:
    """The project's ``verify/`` folder (committed reports)."""
    return project_root() / "verify"


def generated_dir() -> Path:
    """The project's ``generated/`` folder (committed C)."""
    return project_root() / "generated"


def display_path(path: str | Path) -> str:
    """A path as shown in reports: relative to the project when inside it (reports must not
    depend on where the checkout lives)."""
    p = Path(path).resolve()
    try:
        return p.relative_to(project_root().resolve()).as_posix()
    except ValueError:
        return Path(path).name
