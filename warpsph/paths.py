"""The one resolver of every folder a command writes (a run, a sweep, a study, a render), and the
lock that keeps a second process out of it.

A folder is resolved from an output root and a name, or given whole (``--out``):

- a name is one folder name (:data:`~warpsph.config.NAME_PATTERN`): not ``.`` or ``..``, no separator;
- no symbolic link between the output root and the folder (the root itself may be one, as a user
  links ``outputs`` to a larger disk), and the folder itself is not one;
- a folder is *new* (absent or empty), *a run's* (it holds one of :data:`RUN_MARKERS`) or *other*
  (anything else, which is never written into or removed);
- a run's folder is refused unless the command says ``overwrite`` (the old run is removed whole,
  only after the new run has passed its preflight) or ``resume``;
- while a command writes, it holds an advisory lock (``flock``) on :data:`LOCK` in the folder (a
  run's writer process holds it too, so a killed run's folder stays locked while its writer still
  writes the frames it was sent); a second process that finds it held refuses at once.

Every refusal is a :class:`~warpsph.errors.ConfigError`: one line, exit code 2.
"""

from __future__ import annotations

import fcntl
import os
import re
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from warpsph.config import NAME_PATTERN
from warpsph.errors import ConfigError

LOCK = ".warpsph.lock"
RUN_MARKERS = (
    "scene.resolved.yaml",
    "manifest.json",
    "sweep.json",
    "study.json",
    "render.json",
    "plot.json",
    "summary.csv",
    "study.csv",
)
Mode = Literal["new", "overwrite", "resume", "reuse"]
"""new: refuse a run's folder; overwrite: remove it first; resume: it must hold a run; reuse: either
(a sweep's or study's runs on ``--resume``, or a render's own folder)."""


def check_name(name: str, what: str) -> str:
    """``name`` if it is one folder name, else a refusal naming ``what`` (a key or an option)."""
    if not re.fullmatch(NAME_PATTERN[1:-1], name or ""):
        raise ConfigError(
            f"{what}: {name!r} is not a folder name: letters, digits, '_', '.' and '-', not starting with '.' or '-'"
        )
    return name


def _no_links(root: Path, folder: Path, what: str) -> None:
    """Refuse a symbolic link at ``folder`` or between ``root`` and it (``folder`` inside ``root``)."""
    parts = folder.relative_to(root).parts
    for k in range(len(parts)):
        step = root.joinpath(*parts[: k + 1])
        if step.is_symlink():
            raise ConfigError(
                f"{what}: {step} is a symbolic link; warpsph writes only into real folders under the output root "
                f"{root} (remove the link or choose another folder)"
            )


def resolve(root: Path, name: str | None, what: str) -> Path:
    """The folder ``root/name`` (``name`` None: ``root`` itself is the folder, as ``--out`` gives it),
    absolute, checked for escapes and links; nothing is created."""
    root = Path(os.path.abspath(root))
    if name is None:
        if root.is_symlink():
            raise ConfigError(f"{what}: {root} is a symbolic link; give the real folder")
        if root == Path(root.anchor):
            raise ConfigError(f"{what}: {root} is a file system's root; give a folder for the run")
        return root
    folder = root / check_name(name, what)
    _no_links(root, folder, what)
    return folder


def holds_run(folder: Path) -> bool:
    return any((folder / marker).exists() for marker in RUN_MARKERS)


def contents(folder: Path) -> list[str]:
    """The folder's entries other than the lock (none where it does not exist)."""
    if not folder.is_dir():
        return []
    return sorted(entry.name for entry in folder.iterdir() if entry.name != LOCK)


AGAIN = "pass --overwrite to replace it whole, --resume to continue it, or choose another folder"
"""How a run may go on in a folder that holds an earlier output."""


def check_folder(folder: Path, mode: Mode, what: str, again: str = AGAIN) -> None:
    """Refuse what ``mode`` may not write into (nothing is created or removed); ``again`` says how
    the command may write there after all."""
    if folder.exists() and not folder.is_dir():
        raise ConfigError(f"{what}: {folder} is a file, not a folder; choose another output folder")
    entries = contents(folder)
    if not entries:
        if mode == "resume":
            raise ConfigError(f"{what}: {folder} holds no run to resume; run the scene first")
        return
    if not holds_run(folder):
        raise ConfigError(
            f"{what}: {folder} holds files that are not a warpsph output ({', '.join(entries[:3])}"
            f"{', …' if len(entries) > 3 else ''}); choose a new or empty folder"
        )
    links = [name for name in entries if (folder / name).is_symlink()]
    if links and mode != "overwrite":
        raise ConfigError(
            f"{what}: {folder / links[0]} is a symbolic link; warpsph writes only into real folders (remove the "
            "link, or pass --overwrite to replace the run whole)"
        )
    if mode == "new":
        raise ConfigError(f"{what}: {folder} holds an earlier output; {again}")


@dataclass
class FolderLock:
    """An advisory lock held on a folder for as long as this object lives (or until ``release``)."""

    folder: Path
    fd: int

    def release(self) -> None:
        if self.fd >= 0:
            os.close(self.fd)  # closing the descriptor drops the flock
            self.fd = -1

    def __enter__(self) -> FolderLock:
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def lock(folder: Path, what: str) -> FolderLock:
    """Create ``folder`` (and its parents) and lock it; refuse when another process holds the lock."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd = os.open(folder / LOCK, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644)
    except OSError as exc:
        raise ConfigError(f"{what}: cannot write into {folder} ({exc.strerror}); choose another folder") from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        raise ConfigError(
            f"{what}: another warpsph process is writing into {folder}; wait for it to finish or choose another folder"
        ) from None
    os.ftruncate(fd, 0)
    os.write(fd, f"{os.getpid()}\n".encode())
    return FolderLock(folder, fd)


def claim(folder: Path, mode: Mode, what: str, again: str = AGAIN) -> FolderLock:
    """Lock ``folder`` for writing under ``mode``: checked again under the lock (another process may
    have written since), and with ``overwrite`` emptied of the earlier output (the lock stays)."""
    check_folder(folder, mode, what, again)
    held = lock(folder, what)
    try:
        check_folder(folder, mode, what, again)
        if mode == "overwrite":
            clear(folder)
    except BaseException:
        held.release()
        raise
    return held


def clear(folder: Path) -> None:
    """Remove every entry of ``folder`` but the lock; links are removed, never followed."""
    for entry in folder.iterdir():
        if entry.name == LOCK:
            continue
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry)
        else:
            entry.unlink()


def claim_group(
    root: Path, name: str, kind: str, source: Path, runs: list[tuple[str, str]], mode: Mode, what: str
) -> FolderLock:
    """Lock the folder ``root/name`` of a sweep or a study (``kind``) read from the file ``source``,
    whose runs are ``runs`` (each its folder name and its scene's digest), and record them in
    ``<kind>.json``.

    Refused before any run starts: two runs that would share a folder, a run name that is not a
    folder name, and a folder that holds an earlier output unless ``mode`` is ``overwrite``
    (removed whole) or ``resume``, which goes on with the same file's sweep or study (edited or
    not: its changed runs run again) and refuses one of the same name from another file."""
    from warpsph.atomic import atomic_write_json
    from warpsph.reader import read_json

    seen: dict[str, int] = {}
    for k, (run, _) in enumerate(runs):
        check_name(run, f"{what}: run {k}")
        if run in seen:
            raise ConfigError(
                f"{what}: runs {seen[run]} and {k} would share the folder {run} (the same values); remove the duplicate"
            )
        seen[run] = k
    folder = resolve(root, name, f"{what}: name")
    record = folder / f"{kind}.json"
    source = str(Path(source).resolve())
    again = "pass --resume to finish it, --overwrite to replace it whole, or choose another folder"
    held = claim(folder, "reuse" if mode == "resume" else mode, what, again)
    try:
        if mode == "resume" and record.exists():
            earlier = read_json(record, f"the {kind}'s record").get("source")
            if earlier != source:
                raise ConfigError(
                    f"{what}: {folder} holds the {kind} {name!r} of {earlier}, not of {source}; pass --overwrite to "
                    f"replace it, or rename this {kind}"
                )
        atomic_write_json(record, {"kind": kind, "name": name, "source": source, "runs": dict(runs)})
    except BaseException:
        held.release()
        raise
    return held
