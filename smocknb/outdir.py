"""Safe output folders and atomic file writes.

A run writes every file into a fresh temporary folder beside the output folder ``DIR`` and moves it into
place only when everything is written, so ``DIR`` holds either the previous complete run or the new one,
never a mix, and an interrupted or failed run leaves nothing half-written. ``DIR`` may be

- missing or empty: it is created;
- a previous smocknb output (it holds the marker file ``.smocknb-output``, or only smocknb's file names):
  it is replaced as a whole, so no file of the earlier run stays beside the new ones;
- anything else: refused, unless ``force=True`` (``--force``); then the new files are moved in one by one
  (each atomically) and the old smocknb files are removed, while other files are kept.

An input file inside ``DIR`` is never overwritten or removed: such a run is refused.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path

from .errors import OutputError, clean_text

MARKER = ".smocknb-output"
KNOWN_FILES = frozenset({
    "pattern.json", "pattern.svg", "pattern.pdf", "pattern_single_page.pdf", "pattern.dxf", "closed.obj",
    "report.json", "sewing_sheet.html", "preview.obj", "preview.glb", "preview.html", MARKER,
})


def atomic_write(path: str | Path, data: str | bytes, encoding: str = "utf-8") -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder and an atomic rename."""
    path = Path(path)
    raw = data.encode(encoding) if isinstance(data, str) else data
    fd, tmp = tempfile.mkstemp(dir=path.parent if str(path.parent) else ".", prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(raw)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return path


def check_single_output(path: str | Path, inputs: Iterable[str | Path] = (), what: str = "output file") -> Path:
    """Refuse an empty name, a folder, or the path of an input file as a single output file."""
    text = str(path)
    if not text.strip():
        raise OutputError(f"the {what} name is empty; give a file name.")
    p = Path(text)
    if p.is_dir():
        raise OutputError(f"{what} '{clean_text(text)}' is a folder; give a file name.")
    for src in inputs:
        if Path(src).exists() and p.exists() and os.path.samefile(src, p):
            raise OutputError(f"{what} '{clean_text(text)}' is the input file; choose another name.")
    return p


def is_smocknb_output(folder: Path) -> bool:
    """True when ``folder`` holds the marker of a smocknb run or only smocknb's file names."""
    if (folder / MARKER).is_file():
        return True
    names = {p.name for p in folder.iterdir()}
    return bool(names) and names <= KNOWN_FILES


def _inside(path: Path, folder: Path) -> bool:
    try:
        path.resolve().relative_to(folder.resolve())
        return True
    except ValueError:
        return False


class OutputFolder:
    """Context manager: ``with OutputFolder(DIR, inputs=[mesh]) as tmp:`` write files into ``tmp``; on a
    clean exit they replace ``DIR`` (see the module docstring); on an exception (Ctrl-C included) the
    temporary folder is removed and ``DIR`` is untouched. ``.path`` is the folder finally written."""

    def __init__(self, folder: str | Path, inputs: Iterable[str | Path] = (), force: bool = False) -> None:
        text = str(folder)
        if not text.strip():
            raise OutputError("the output folder name is empty; give --out DIR.")
        self.path = Path(text).expanduser().absolute()
        self.force = force
        shown = clean_text(text)
        if self.path.exists() and not self.path.is_dir():
            raise OutputError(f"output folder '{shown}' is an existing file; choose another --out.")
        for src in inputs:
            p = Path(str(src))
            if p.exists() and _inside(p, self.path):
                raise OutputError(f"the input '{clean_text(p.name)}' lies inside the output folder '{shown}', "
                                  "which a run replaces; choose another --out (or move the input).")
        self.replace = True
        if self.path.is_dir() and any(self.path.iterdir()):
            if not is_smocknb_output(self.path):
                if not force:
                    raise OutputError(f"output folder '{shown}' is not empty and is not a smocknb output; choose "
                                      "another --out, or add --force to write into it (other files are kept).")
                self.replace = False
        self.tmp: Path | None = None

    def __enter__(self) -> Path:
        parent = self.path.parent
        parent.mkdir(parents=True, exist_ok=True)
        self.tmp = Path(tempfile.mkdtemp(dir=parent, prefix=f".{self.path.name}.partial-"))
        return self.tmp

    def __exit__(self, exc_type: object, exc: object, tb: object) -> None:
        assert self.tmp is not None
        if exc_type is not None:
            shutil.rmtree(self.tmp, ignore_errors=True)
            return
        try:
            (self.tmp / MARKER).write_text("written by smocknb; the folder is replaced by the next run\n",
                                           encoding="utf-8")
            self._commit()
        except BaseException:
            shutil.rmtree(self.tmp, ignore_errors=True)
            raise

    def _commit(self) -> None:
        assert self.tmp is not None
        if not self.path.exists():
            os.replace(self.tmp, self.path)
            return
        if self.replace:  # a previous smocknb output (or empty): swap the folders
            old = Path(tempfile.mkdtemp(dir=self.path.parent, prefix=f".{self.path.name}.old-"))
            os.rmdir(old)
            os.replace(self.path, old)
            try:
                os.replace(self.tmp, self.path)
            except BaseException:
                os.replace(old, self.path)
                raise
            shutil.rmtree(old, ignore_errors=True)
            return
        # --force into a foreign folder: keep the other files, drop the earlier smocknb files
        new = {p.name for p in self.tmp.iterdir()}
        for name in KNOWN_FILES - new:
            with contextlib.suppress(FileNotFoundError):
                (self.path / name).unlink()
        for p in self.tmp.iterdir():
            os.replace(p, self.path / p.name)
        shutil.rmtree(self.tmp, ignore_errors=True)


@contextlib.contextmanager
def output_folder(folder: str | Path, inputs: Iterable[str | Path] = (), force: bool = False) -> Iterator[Path]:
    """Functional form of :class:`OutputFolder`."""
    with OutputFolder(folder, inputs=inputs, force=force) as tmp:
        yield tmp
