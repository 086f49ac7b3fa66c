"""Advisers: GVFs learned in simulation, frozen, and carried to the real robot (Sherstan & Pilarski, Fig. 6).

An adviser is plain data: its question (GVF names, targets, gammas, form), its feature spec (the signals it reads,
their ranges and tiling) and its weights.  On disk it is a folder with ``adviser.json`` and ``weights.npz``
(no pickle anywhere: the weights load with ``allow_pickle=False``, the JSON is checked key by key).

In MLflow it is logged twice by ``log_adviser``: the folder as the run artifact ``adviser`` and, for the model
registry, an MLflow pyfunc model (defined from code, ``transfer/sim2real/adviser_model.py``, so nothing is pickled) whose
``predict`` takes a table of signals and returns the adviser's predictions.  ``load_adviser`` accepts a local path,
``runs:/RUN_ID/adviser`` or ``models:/NAME/VERSION`` and always reads the plain files.
"""
from __future__ import annotations

import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from gvf.features import FeatureSpec
from gvf.learners import FORMS, Horde
from gvf.topology import FeaturesDef, FeatureSignal

__all__ = ["Adviser", "AdviserError", "find_adviser_folder", "ADVISER_FORMAT"]

ADVISER_FORMAT = "gvf-adviser/1"


class AdviserError(ValueError):
    """An adviser that cannot be used: unreadable, inconsistent, or asking for signals the log lacks."""


@dataclass
class Adviser:
    names: list
    targets: list
    gammas: np.ndarray
    form: str
    spec: dict  # FeatureSpec.describe()
    weights: np.ndarray  # (n_gvf, n_features)
    learner: dict = field(default_factory=dict)
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        self.gammas = np.asarray(self.gammas, dtype=np.float64)
        self.weights = np.asarray(self.weights, dtype=np.float64)
        n = len(self.names)
        if not (len(self.targets) == n == self.gammas.size):
            raise AdviserError(f"adviser: {n} names, {len(self.targets)} targets, {self.gammas.size} gammas")
        if self.form not in FORMS:
            raise AdviserError(f"adviser: form must be one of {FORMS}, got '{self.form}'")
        if np.any((self.gammas < 0) | (self.gammas >= 1)):
            raise AdviserError(f"adviser: gammas must lie in [0, 1), got {self.gammas.tolist()}")
        try:
            fs = FeatureSpec.from_description(self.spec)
        except ValueError as e:
            raise AdviserError(f"adviser: {e}") from None
        if self.weights.shape != (n, fs.n_features):
            raise AdviserError(f"adviser: weights have shape {self.weights.shape}, but {n} GVFs over the feature spec's "
                               f"{fs.n_features} features need ({n}, {fs.n_features})")
        if not np.all(np.isfinite(self.weights)):
            raise AdviserError("adviser: weights are not finite")

    # ------------------------------------------------------------------------------------------------------------
    @classmethod
    def from_horde(cls, horde: Horde, spec: FeatureSpec, targets: Sequence[str], meta: Mapping | None = None):
        return cls(names=list(horde.names), targets=list(targets), gammas=horde.gamma.copy(), form=horde.form,
                   spec=spec.describe(), weights=horde.weights.astype(np.float64),
                   learner={"trace": horde.trace, "lam": horde.lam.tolist(), "alpha": horde.alpha.tolist()},
                   meta=dict(meta or {}))

    @property
    def signals(self) -> list:
        return [s["name"] for s in self.spec["signals"]]

    def feature_spec(self) -> FeatureSpec:
        return FeatureSpec.from_description(self.spec)

    def features_def(self):
        """The adviser's feature spec as a topology layer's ``FeaturesDef``: the real stream is encoded exactly as the
        simulated one was."""

        sp = self.spec
        return FeaturesDef(signals=[FeatureSignal(s["name"], s["low"], s["high"], s["tiles"], s.get("single", True))
                                    for s in sp["signals"]], pairs=[list(p) for p in sp.get("pairs", [])],
                           tilings=sp["tilings"], history=sp.get("history", 0), pair_tiles=sp.get("pair_tiles"))

    def load_into(self, horde, what: str = "adviser") -> None:
        """Set ``horde``'s weights to the adviser's, after checking that it asks the same questions (gammas) over the
        same features (shape): a frozen adviser layer, or the real GVFs of a warm start."""
        if (horde.n_gvf, horde.n_features) != self.weights.shape:
            raise AdviserError(f"{what}: the adviser's weights {self.weights.shape} do not fit the layer's "
                               f"{(horde.n_gvf, horde.n_features)} (GVFs, features): its features differ")
        if not np.allclose(horde.gamma, self.gammas):
            raise AdviserError(f"{what}: the adviser answers gammas {self.gammas.tolist()}, the questions ask "
                               f"{horde.gamma.tolist()}")
        horde.weights = self.weights

    def check_signals(self, available: Sequence[str], source: str = "the log") -> None:
        missing = [s for s in self.signals if s not in set(available)]
        if missing:
            raise AdviserError(f"adviser {self.names}: its features read {missing}, which {source} does not have "
                               f"(it has {sorted(available)})")

    def frozen_horde(self) -> Horde:
        """A Horde with the adviser's weights and alpha = 0: it predicts, it does not learn."""
        h = Horde(self.weights.shape[1], self.gammas, lam=0.0, alpha=0.0, form=self.form, names=self.names)
        h.weights = self.weights
        return h

    def predict_table(self, table: Mapping[str, np.ndarray]) -> np.ndarray:
        """Frozen predictions theta^T phi_t for every step of a signal table: (T, n_gvf)."""
        self.check_signals(list(table), "the table")
        active = self.feature_spec().encode_table(table)
        # binary features: theta^T phi_t is the sum of the active weights
        return self.weights.T[active].sum(axis=1)

    # ------------------------------------------------------------------------------------------------------------
    def save(self, folder) -> Path:
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        np.savez(folder / "weights.npz", weights=self.weights)
        doc = {"format": ADVISER_FORMAT, "names": self.names, "targets": self.targets, "gammas": self.gammas.tolist(),
               "form": self.form, "spec": self.spec, "learner": self.learner, "meta": self.meta}
        (folder / "adviser.json").write_text(json.dumps(doc, indent=1, default=str))
        return folder

    @classmethod
    def load(cls, folder) -> "Adviser":
        folder = Path(folder)
        js, npz = folder / "adviser.json", folder / "weights.npz"
        try:
            doc = json.loads(js.read_text())
        except (OSError, ValueError) as e:  # ValueError: not JSON, or not UTF-8 text
            raise AdviserError(f"adviser: cannot read {js}: {e}") from None
        if not isinstance(doc, dict) or doc.get("format") != ADVISER_FORMAT:
            raise AdviserError(f"adviser: {js} is not an adviser file (format {ADVISER_FORMAT!r} expected)")
        missing = [k for k in ("names", "targets", "gammas", "form", "spec") if k not in doc]
        if missing:
            raise AdviserError(f"adviser: {js} lacks key(s) {missing}")
        for key, kind, item, what in _JSON_KEYS:
            value = doc.get(key, {})
            if not isinstance(value, kind) or (item is not None and not all(
                    isinstance(x, item) and not isinstance(x, bool) for x in value)):
                raise AdviserError(f"adviser: {js}: key '{key}' must be {what}, got {json.dumps(value)[:80]}")
        try:
            n_features = FeatureSpec.from_description(doc["spec"]).n_features
        except ValueError as e:
            raise AdviserError(f"adviser: {js}: key 'spec': {e}") from None
        weights = _read_weights(npz, (len(doc["names"]), n_features))
        try:
            return cls(names=list(doc["names"]), targets=list(doc["targets"]), gammas=doc["gammas"], form=doc["form"],
                       spec=doc["spec"], weights=weights, learner=doc.get("learner", {}), meta=doc.get("meta", {}))
        except AdviserError as e:
            raise AdviserError(f"{e} (in {folder})") from None


#: The keys of adviser.json: (key, type, type of each item or None, what is expected).
_JSON_KEYS = (("names", list, str, "a list of GVF names (strings)"),
              ("targets", list, str, "a list of target signal names (strings)"),
              ("gammas", list, (int, float), "a list of numbers"),
              ("form", str, None, "a string"),
              ("spec", dict, None, "a feature spec (an object)"),
              ("learner", dict, None, "an object"),
              ("meta", dict, None, "an object"))


def _read_weights(npz: Path, shape: tuple) -> np.ndarray:
    """The array ``weights`` of ``weights.npz``, a zip of ``.npy`` files.  Its header is checked first -- real
    numbers (no object dtype: nothing is unpickled), the ``shape`` the adviser needs -- so no pickle and no
    oversized array is ever read."""
    where = f"adviser: cannot read weights from {npz} (a plain float array 'weights' of shape {shape}, no pickle)"
    try:
        with zipfile.ZipFile(npz) as z:
            if "weights.npy" not in z.namelist():
                raise AdviserError(f"{where}: the archive holds {z.namelist()}")
            with z.open("weights.npy") as fh:
                version = np.lib.format.read_magic(fh)
                if version not in ((1, 0), (2, 0)):
                    raise AdviserError(f"{where}: .npy format version {version} (expected 1.0 or 2.0)")
                read_header = np.lib.format.read_array_header_1_0 if version == (1, 0) else \
                    np.lib.format.read_array_header_2_0
                got, _, dtype = read_header(fh)
            if dtype.hasobject or dtype.kind not in "iuf":
                raise AdviserError(f"{where}: dtype {dtype}")
            if tuple(got) != tuple(shape):
                raise AdviserError(f"adviser: weights have shape {tuple(got)}, but {shape[0]} GVFs over the feature "
                                   f"spec's {shape[1]} features need {tuple(shape)} ({npz})")
            with np.load(npz, allow_pickle=False) as f:
                return np.array(f["weights"], dtype=np.float64)
    except AdviserError:
        raise
    except (OSError, EOFError, ValueError, KeyError, zipfile.BadZipFile) as e:  # incl. a truncated or non-zip file
        raise AdviserError(f"{where}: {type(e).__name__}: {e}") from None


def find_adviser_folder(root: Path) -> Path:
    """The adviser folder at ``root`` or the first one below it (an MLflow artifact download nests it)."""
    if (root / "adviser.json").exists():
        return root
    hits = sorted(root.rglob("adviser.json"))
    if not hits:
        raise AdviserError(f"adviser: no adviser.json under {root}")
    return hits[0].parent
