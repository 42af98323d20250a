"""The output folder of a ``bench`` or ``run``: refuse, resume or clear it; write each episode as it finishes.

A folder holding results is never written into silently: ``resume`` keeps every finished episode whose
scenario content, method configuration, seed, code version and ``coneqsa.toml`` (``--config``) match
the new run and runs the rest; ``force`` first removes what a run writes (and nothing else).
``manifest.json`` records the dataset digest, methods, seed, code version, the config's digest (all of
it: roles, annotator, embedder, environment), which annotator, embedder and environment ran, and the
digest of the vocabulary (categories and room priors) in use; a resume with another vocabulary is refused.
Every file is written to a temporary name and then renamed (``os.replace``), so an interrupted run
leaves whole files only; an episode counts as finished when its record
(``episodes/<method>/<scenario>.json``) names the digest of its log.
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import json
import os
import shutil
import subprocess
import tempfile
import threading
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from coneqsa.bench.runner import Episode, log_text
from coneqsa.catalog import Vocabulary, builtin_vocabulary
from coneqsa.dataset.io import dump_dataset, scenario_digest
from coneqsa.dataset.schema import Dataset
from coneqsa.errors import ConEQsAError, writing
from coneqsa.methods import MethodLike, ResolvedMethod, resolve
from coneqsa.metrics import ROW_FIELDS, QuestionResult
from coneqsa.protocol import read_log

__all__ = [
    "MANIFEST",
    "OutputFolder",
    "OutputFolderError",
    "RunFolder",
    "atomic_write_text",
    "backends",
    "code_version",
    "config_digest",
    "dataset_digest",
    "method_digest",
    "output_files",
    "package_digest",
    "read_run_folder",
    "vocabulary_record",
    "write_dataset_streamed",
]

MANIFEST = "manifest.json"
#: Everything a bench, run or report writes into its folder; ``force`` removes these and nothing else.
OUTPUTS: tuple[str, ...] = (MANIFEST, "summary.json", "intervals.json", "paired.json", "questions.csv",
                            "dataset.json", "logs", "episodes", "report.html")
_TMP = ".tmp-"
_TRASH = f"{_TMP}removing-"  # a folder of a previous run, moved aside by ``force`` and being removed


class OutputFolderError(ConEQsAError):
    """An output folder that cannot be used as asked (holds results, is a file, cannot be written)."""


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and a rename: readers see old or new, never half.
    A failure (full disk, no permission) is an ``OutputError`` naming ``path``, and leaves no temporary file."""
    tmp = path.with_name(f"{_TMP}{path.name}")
    with writing(path), _removed_on_failure(tmp):
        path.parent.mkdir(parents=True, exist_ok=True)
        with tmp.open("w", encoding="utf-8", newline="") as fh:
            fh.write(text)
        os.replace(tmp, path)


@contextmanager
def _removed_on_failure(tmp: Path) -> Iterator[None]:
    """Remove the temporary file ``tmp`` when the block that writes it fails (a full disk keeps no half file)."""
    try:
        yield
    except BaseException:
        with suppress(OSError):
            tmp.unlink(missing_ok=True)
        raise


def write_dataset_streamed(ds: Dataset, path: Path) -> None:
    """Write ``dump_dataset(ds)``'s bytes one scenario at a time (a large dataset is never one string),
    through a temporary file renamed at the end, so an interrupted write leaves no half file."""
    head = json.dumps({**ds.model_dump(mode="json", exclude={"scenarios"}), "scenarios": []}, indent=1,
                      ensure_ascii=False)
    before, after = head.split('"scenarios": []', 1)
    tmp = path.with_name(f"{_TMP}{path.name}")
    with writing(path), _removed_on_failure(tmp):
        path.parent.mkdir(parents=True, exist_ok=True)
        with tmp.open("w", encoding="utf-8", newline="") as fh:
            fh.write(before + '"scenarios": [')
            for i, sc in enumerate(ds.scenarios):
                data = sc.model_dump(mode="json")
                for q in data["questions"]:
                    q["meta"] = _sorted(q["meta"])
                text = json.dumps(data, indent=1, ensure_ascii=False).replace("\n", "\n  ")
                fh.write(("," if i else "") + "\n  " + text)
            fh.write(("\n ]" if ds.scenarios else "]") + after + "\n")
        os.replace(tmp, path)


def _sorted(value: object) -> object:
    if isinstance(value, dict):
        return {k: _sorted(value[k]) for k in sorted(value)}
    if isinstance(value, list):
        return [_sorted(v) for v in value]
    return value


#: The files of the package whose content decides an episode (compiled caches are left out).
_VERSIONED_SUFFIXES = frozenset({".py", ".json", ".jsonl", ".toml", ".txt", ".md"})


def code_version() -> str:
    """The package version and a digest of its source and data files (the vocabulary, the commonsense, the
    concept index, the prompts): a resumed run reuses only episodes of this code and this data."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        v = version("coneqsa")
    except PackageNotFoundError:
        v = "0"
    return f"{v}+{package_digest(Path(__file__).resolve().parents[1])}"


def package_digest(root: Path) -> str:
    """First 12 hex of a digest of every source and data file under ``root`` (paths and contents)."""
    h = hashlib.sha256()
    files = [p for p in root.rglob("*") if p.is_file() and p.suffix in _VERSIONED_SUFFIXES
             and "__pycache__" not in p.parts]
    for p in sorted(files):
        h.update(p.relative_to(root).as_posix().encode())
        h.update(b"\0")
        h.update(p.read_bytes())
    return h.hexdigest()[:12]


def dataset_digest(dataset: Dataset) -> str:
    """The digest ``manifest.json`` records for a dataset (of ``dump_dataset``'s text, first 16 hex): two runs
    with the same digest ran on the same scenarios, scenes and questions."""
    return _text_digest(dump_dataset(dataset))


def _text_digest(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def method_digest(method: ResolvedMethod) -> str:
    """Digest of a method's whole normalized spec (every role's implementation and parameters, the agent
    settings) and of where each plugin implementation comes from (distribution, version, source digest),
    first 16 hex: a resume never keeps episodes of another method or of an older plugin."""
    text = json.dumps({"spec": method.spec.model_dump(mode="json"), "code": method.identities()}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def vocabulary_record(vocab: Vocabulary) -> dict[str, Any]:
    """What ``manifest.json`` says of the vocabulary in use: its digest (categories, priors, order), files,
    and the user's categories (those that enter houses marked)."""
    return {"digest": vocab.digest, "sources": list(vocab.sources), "categories": len(vocab.categories),
            "user_categories": sorted(vocab.user), "in_houses": sorted(vocab.in_houses)}


def config_digest(config: Any) -> str | None:
    """Digest of a ``ConeqsaConfig`` (first 16 hex), or None for no config (every role symbolic).

    A config holds no secret (only the NAMES of key variables), so the digest is of all of it."""
    if config is None:
        return None
    text = json.dumps(config.model_dump(mode="json"), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def backends(config: Any) -> dict[str, str]:
    """Which annotator, embedder and environment a run's ``ConeqsaConfig`` runs (None: the defaults)."""
    if config is None:
        return {"annotator": "simulated", "embedder": "hashing", "environment": "builtin"}
    return {"annotator": config.annotator.kind, "embedder": config.embedder.kind,
            "environment": config.environment.kind}


@dataclass(frozen=True, slots=True)
class _Key:
    """What makes a finished episode reusable: the same scenario content, method, seed, code and config."""

    scenario_digest: str
    method_digest: str
    seed: int
    code_version: str
    config_digest: str | None = None


class OutputFolder:
    """A checked output folder; ``begin`` starts (or resumes) a run in it, ``save`` writes each episode."""

    def __init__(self, path: Path, resume: bool, force: bool = False) -> None:
        self.path, self.resume, self.force = path, resume, force
        self._keys: dict[tuple[str, str], _Key] = {}
        self._removing: list[Callable[[], object]] = []
        self.mismatched = 0  # finished episodes of this run's (method, scenario) pairs that begin() did not reuse

    @classmethod
    def open(cls, path: Path, *, resume: bool, force: bool, option: str = "--out") -> OutputFolder:
        """Check ``path`` before any work, changing nothing: a folder (or nothing yet) that can be written,
        and, when it already holds results, ``resume`` or ``force`` (whose clearing ``begin`` does)."""
        if resume and force:
            raise OutputFolderError(f"{option} {path}: --resume and --force exclude each other; choose one")
        if path.exists() and not path.is_dir():
            raise OutputFolderError(f"{option} {path}: is a file, not a folder; choose a folder")
        held = [n for n in OUTPUTS if (path / n).exists()]
        if held and not (resume or force):
            shown = ", ".join(held[:3]) + (", ..." if len(held) > 3 else "")
            raise OutputFolderError(f"{option} {path}: already holds results ({shown}); "
                                    "add --resume to finish that run, --force to clear it, or pick another folder")
        if held and resume and not (path / MANIFEST).is_file():
            raise OutputFolderError(f"{option} {path}: holds results but no {MANIFEST} (an older coneqsa wrote "
                                    "it), so it cannot be resumed; use --force to clear it")
        _check_writable(path, option)
        return cls(path, resume, force)

    def begin(self, dataset: Dataset, configs: Sequence[MethodLike], seed: int,
              model_config: Any = None, vocabulary: Vocabulary | None = None) -> dict[tuple[str, int], Episode]:
        """Write the manifest and ``dataset.json``; return the finished episodes that this run reuses.
        ``model_config`` is the run's ``ConeqsaConfig`` (None without ``--config``); ``vocabulary`` the
        categories and priors in use (default the built-in ones): a resumed run whose manifest names
        another vocabulary is refused (``OutputFolderError``), since its houses and questions would differ.

        ``dataset`` has its scenes inline. Every other result in the folder (other methods or scenarios,
        another seed, other code, and the summaries of the previous run) is removed, so that stale files
        never mix with the new ones. A folder that cannot be written is an ``OutputError`` naming it."""
        vocab = vocabulary if vocabulary is not None else builtin_vocabulary()
        if self.resume:
            self._check_vocabulary(vocab)
        with writing(self.path):
            self.path.mkdir(parents=True, exist_ok=True)
            for trash in self.path.glob(f"{_TRASH}*"):  # what an interrupted run had still to remove
                shutil.rmtree(trash, ignore_errors=True)
            for tmp in self.path.rglob(f"{_TMP}*"):
                if not tmp.is_dir():
                    tmp.unlink()
            if self.force:
                for name in OUTPUTS:
                    target = self.path / name
                    if target.is_dir():
                        self._discard(target)
                    elif target.exists():
                        target.unlink()
        configs = [resolve(c) for c in configs]
        version = code_version()
        digests = {sc.id: scenario_digest(sc) for sc in dataset.scenarios}
        index = {sc.id: i for i, sc in enumerate(dataset.scenarios)}
        cfg_digest = config_digest(model_config)
        methods = {c.name: method_digest(c) for c in configs}
        wanted = {(c.name, sid): _Key(digests[sid], methods[c.name], seed, version, cfg_digest)
                  for c in configs for sid in digests}
        finished = self._finished(wanted, index) if self.resume else {}
        self.mismatched = sum(1 for m, sid in wanted if self._record(m, sid).is_file()) - len(finished)
        with writing(self.path):
            self._remove_stale({(m, sid) for m, sid in wanted if (m, index[sid]) in finished})
        dataset_text = dump_dataset(dataset)
        manifest = {
            "dataset": {"name": dataset.name, "split": dataset.split,
                        "digest": _text_digest(dataset_text),
                        "scenarios": len(dataset.scenarios)},
            "methods": methods,
            "seed": seed,
            "code_version": version,
            "config_digest": cfg_digest,
            "backends": backends(model_config),
            "vocabulary": vocabulary_record(vocab),
        }
        atomic_write_text(self.path / MANIFEST, json.dumps(manifest, indent=2) + "\n")
        atomic_write_text(self.path / "dataset.json", dataset_text)
        self._keys = wanted
        return finished

    def _check_vocabulary(self, vocab: Vocabulary) -> None:
        """Refuse to resume a run made with another vocabulary (a manifest before vocabularies names none)."""
        try:
            old = json.loads((self.path / MANIFEST).read_text(encoding="utf-8")).get("vocabulary")
        except (OSError, ValueError, AttributeError):
            return  # a manifest that cannot be read is judged where episodes are matched
        if not isinstance(old, dict) or old.get("digest") in (None, vocab.digest):
            return
        was = ", ".join(old.get("sources") or ["built-in"])
        now = ", ".join(vocab.sources)
        raise OutputFolderError(f"--out {self.path}: cannot resume: the run used vocabulary {old['digest'][:19]} "
                                f"({was}), this one {vocab.digest[:19]} ({now}); use the same --vocabulary, "
                                "or --force to start again")

    def finish(self) -> None:
        """Wait until the folders that ``begin`` moved aside (``force``) are removed."""
        for wait in self._removing:
            wait()
        self._removing.clear()

    def _discard(self, folder: Path) -> None:
        """Move ``folder`` aside under a hidden name at once and remove it in the background: removing
        hundreds of files written a moment before can block for a second, which the run need not wait for
        (``finish`` waits; whatever an interrupted run leaves, the next ``begin`` removes).

        Where there is an ``rm`` it is a process of its own (no thread alive when the episode workers are
        forked; it finishes even after Ctrl-C), elsewhere a thread."""
        trash = Path(tempfile.mkdtemp(prefix=_TRASH, dir=self.path))
        os.replace(folder, trash / folder.name)
        rm = shutil.which("rm") if os.name == "posix" else None
        if rm is not None:
            proc = subprocess.Popen([rm, "-rf", "--", str(trash)], stdin=subprocess.DEVNULL,
                                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
            self._removing.append(proc.wait)
        else:
            t = threading.Thread(target=shutil.rmtree, args=(trash,), kwargs={"ignore_errors": True},
                                 name=f"remove {trash}")
            t.start()
            self._removing.append(t.join)

    def save(self, ep: Episode) -> None:
        """Write one finished episode: its log, then the record naming the log's digest (that order, so a
        record never points at a half-written log). A failed episode's record says why, and has no log: a
        resumed run runs it again."""
        key = self._keys[(ep.method, ep.scenario)]
        log = self._log(ep.method, ep.scenario)
        if ep.failure is not None:
            log.unlink(missing_ok=True)
            record = {"method": ep.method, "scenario": ep.scenario, **dataclasses.asdict(key), "failure": ep.failure}
            atomic_write_text(self._record(ep.method, ep.scenario), json.dumps(record, indent=1) + "\n")
            return
        text = log_text(ep)
        atomic_write_text(log, text)
        record = {"method": ep.method, "scenario": ep.scenario, **dataclasses.asdict(key), "steps": ep.steps,
                  "wall_s": ep.wall_s, "model_calls": ep.model_calls,
                  "log_sha256": hashlib.sha256(text.encode()).hexdigest()}
        atomic_write_text(self._record(ep.method, ep.scenario), json.dumps(record, indent=1) + "\n")

    # ------------------------------------------------------------------------------------------ inside
    def _log(self, method: str, scenario: str) -> Path:
        return self.path / "logs" / method / f"{scenario}.jsonl"

    def _record(self, method: str, scenario: str) -> Path:
        return self.path / "episodes" / method / f"{scenario}.json"

    def _finished(self, wanted: Mapping[tuple[str, str], _Key],
                  index: Mapping[str, int]) -> dict[tuple[str, int], Episode]:
        out: dict[tuple[str, int], Episode] = {}
        for (m, sid), key in wanted.items():
            ep = self._load(m, sid, index[sid], key)
            if ep is not None:
                out[(m, index[sid])] = ep
        return out

    def _load(self, method: str, scenario: str, idx: int, key: _Key) -> Episode | None:
        """The finished episode if its record matches ``key`` and its log is the one the record names."""
        try:
            rec = json.loads(self._record(method, scenario).read_text(encoding="utf-8"))
            data = self._log(method, scenario).read_bytes()
        except (OSError, ValueError):
            return None
        if not isinstance(rec, dict) or _Key(rec.get("scenario_digest"), rec.get("method_digest"), rec.get("seed"),
                                             rec.get("code_version"), rec.get("config_digest")) != key:
            return None
        if rec.get("log_sha256") != hashlib.sha256(data).hexdigest():
            return None
        try:
            events = tuple(read_log(self._log(method, scenario)))
        except ConEQsAError:
            return None
        calls = {str(k): int(v) for k, v in dict(rec.get("model_calls") or {}).items()}
        return Episode(method, idx, scenario, events, int(rec["steps"]), float(rec["wall_s"]), calls)

    def _remove_stale(self, keep: set[tuple[str, str]]) -> None:
        for name in ("summary.json", "intervals.json", "paired.json", "questions.csv", "report.html"):
            (self.path / name).unlink(missing_ok=True)
        for sub, suffix in (("logs", ".jsonl"), ("episodes", ".json")):
            for p in sorted((self.path / sub).glob(f"*/*{suffix}")):
                if (p.parent.name, p.name[: -len(suffix)]) not in keep:
                    p.unlink()


@dataclass(frozen=True, slots=True)
class RunFolder:
    """A finished bench or run folder as read back: its manifest's dataset and seed, and each method's
    per-question results (``questions.csv``, in the order written)."""

    path: Path
    dataset_name: str
    dataset_digest: str
    scenarios: int
    seed: int
    config_digest: str | None
    results: dict[str, tuple[QuestionResult, ...]]

    @property
    def methods(self) -> tuple[str, ...]:
        return tuple(self.results)


def read_run_folder(path: Path) -> RunFolder:
    """Read ``manifest.json`` and ``questions.csv`` of a finished run (a run writes questions.csv last, so an
    interrupted one has none); anything missing or malformed is an ``OutputFolderError`` naming the file."""
    manifest_path, questions_path = path / MANIFEST, path / "questions.csv"
    for p in (manifest_path, questions_path):
        if not p.is_file():
            what = "not a finished bench or run folder" if path.is_dir() else "not a folder"
            raise OutputFolderError(f"{p}: not found ({path} is {what})")
    try:
        manifest = json.loads(manifest_path.read_text(encoding="utf-8"))
        ds = manifest["dataset"]
        name, digest, n, seed = str(ds["name"]), str(ds["digest"]), int(ds["scenarios"]), int(manifest["seed"])
        cfg = manifest.get("config_digest")
        methods = [str(m) for m in manifest["methods"]]
    except (ValueError, KeyError, TypeError) as exc:
        raise OutputFolderError(f"{manifest_path}: malformed manifest ({type(exc).__name__}: {exc})") from None
    results: dict[str, list[QuestionResult]] = {m: [] for m in methods}
    with questions_path.open(newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        if reader.fieldnames is None or list(reader.fieldnames) != ["method", *ROW_FIELDS]:
            raise OutputFolderError(f"{questions_path}: unexpected header (not written by this coneqsa)")
        for line, row in enumerate(reader, start=2):
            try:
                r = QuestionResult.from_row(row)
            except ValueError as exc:
                raise OutputFolderError(f"{questions_path}:{line}: {exc}") from None
            if row["method"] not in results:
                raise OutputFolderError(f"{questions_path}:{line}: method {row['method']!r} is not in {MANIFEST}")
            results[row["method"]].append(r)
    return RunFolder(path, name, digest, n, seed, None if cfg is None else str(cfg),
                     {m: tuple(rs) for m, rs in results.items() if rs})


def output_files(folder: Path) -> dict[Path, bytes | dict]:
    """Every file a run wrote in ``folder``, by path: its bytes, or for an episode record (``episodes/``) its
    JSON less the measured ``wall_s``. Two runs of one bench (embedded, lockstep, workers) give equal maps."""
    out: dict[Path, bytes | dict] = {}
    for p in sorted(folder.rglob("*")):
        if p.is_file() and p.parent.parent.name == "episodes":
            rec = json.loads(p.read_text(encoding="utf-8"))
            rec.pop("wall_s", None)
            out[p.relative_to(folder)] = rec
        elif p.is_file():
            out[p.relative_to(folder)] = p.read_bytes()
    return out


def _check_writable(path: Path, option: str) -> None:
    """Fail now, not after the last episode, when ``path`` cannot be written: a scratch file in it when it
    exists, else its nearest existing parent must be a folder this process may write to."""
    try:
        if path.is_dir():
            probe = path / f"{_TMP}probe"
            probe.write_bytes(b"")
            probe.unlink()
            return
        parent = path.parent
        while not parent.exists():
            parent = parent.parent
        if not parent.is_dir():
            raise NotADirectoryError(20, "Not a directory")
        if not os.access(parent, os.W_OK | os.X_OK):
            raise PermissionError(13, "Permission denied")
    except OSError as exc:
        why = exc.strerror or type(exc).__name__
        raise OutputFolderError(f"{option} {path}: cannot write there ({why}); choose a folder you can write to"
                                ) from None
