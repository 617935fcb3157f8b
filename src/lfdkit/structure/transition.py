"""Transition classifiers of the FSA (Niekum et al. 2013, Sec. IV-B), saved without pickle.

A :class:`TransitionClassifier` maps an observation feature vector ``(d,)`` to a successor node
id. Any scikit-learn classifier can be plugged in; it is saved as JSON numbers plus arrays:

- its constructor parameters (``get_params(deep=False)``; each must be a JSON scalar);
- its training data ``x (n, d)``, ``y (n,)`` -- for k-nearest neighbours these *are* the
  parameters, and loading refits on them (exactly the same classifier);
- for linear classifiers (:class:`sklearn.linear_model.LogisticRegression` and every other
  ``LinearClassifierMixin``) also ``coef_``, ``intercept_`` and ``classes_``, restored as they
  were, without refitting.

Loading constructs only scikit-learn classifiers found by name in
``sklearn.utils.discovery.all_estimators(type_filter="classifier")``; nothing from the file runs.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from sklearn.base import clone
from sklearn.linear_model import LogisticRegression
from sklearn.linear_model._base import LinearClassifierMixin
from sklearn.neighbors import KNeighborsClassifier

from lfdkit.structure.exemplar import StructureError

__all__ = ["CLASSIFIERS", "TransitionClassifier", "make_estimator"]

CLASSIFIERS = ("knn", "logistic")
"""Classifiers known by name; any scikit-learn classifier instance is accepted too."""

_SCALARS = (type(None), bool, int, float, str)


def make_estimator(classifier: Any, *, n_neighbors: int = 1, random_state: int | None = 0):
    """An unfitted scikit-learn classifier: "knn" (``n_neighbors``, default 1: the paper's
    nearest neighbour), "logistic", or a copy of the classifier instance given."""
    if isinstance(classifier, str):
        if classifier == "knn":
            return KNeighborsClassifier(n_neighbors=n_neighbors)
        if classifier == "logistic":
            return LogisticRegression(max_iter=2000, random_state=random_state)
        raise StructureError("params.classifier", f"unknown classifier {classifier!r}; use "
                             f"one of {CLASSIFIERS} or a scikit-learn classifier instance")
    if not (hasattr(classifier, "fit") and hasattr(classifier, "predict")
            and hasattr(classifier, "get_params")):
        raise StructureError("params.classifier", f"{classifier!r} is not a scikit-learn "
                             "classifier")
    return clone(classifier)


def _estimator_class(name: str, where: str):
    if name == "KNeighborsClassifier":
        return KNeighborsClassifier
    if name == "LogisticRegression":
        return LogisticRegression
    from sklearn.utils.discovery import all_estimators

    found = dict(all_estimators(type_filter="classifier"))
    if name not in found:
        raise StructureError(f"{where}.type", f"{name!r} is not a scikit-learn classifier")
    return found[name]


class TransitionClassifier:
    """A fitted classifier from observation features to successor ids (module docstring).

    With a single class in the training data it predicts that class (no estimator fitted).
    """

    def __init__(self, estimator: Any) -> None:
        self.estimator = estimator

    def fit(self, x: np.ndarray, y: np.ndarray) -> TransitionClassifier:
        """Train on features ``x (n, d)`` labelled with successor ids ``y (n,)``."""
        self.x_ = np.array(x, dtype=float).reshape(len(y), -1)
        self.y_ = np.asarray(y, dtype=int).reshape(-1)
        self.classes_ = np.unique(self.y_)
        est = clone(self.estimator)
        if isinstance(est, KNeighborsClassifier):
            est.set_params(n_neighbors=min(est.n_neighbors, len(self.y_)))
        self.fitted_ = None if len(self.classes_) == 1 else est.fit(self.x_, self.y_)
        self.type_ = type(est).__name__
        self.params_ = est.get_params(deep=False)
        return self

    def predict(self, x: np.ndarray) -> int:
        """The successor id for one feature vector ``x (d,)``."""
        if self.fitted_ is None:
            return int(self.classes_[0])
        return int(self.fitted_.predict(np.asarray(x, dtype=float).reshape(1, -1))[0])

    # ------------------------------------------------------------ serialise
    def to_dict(self, where: str = "classifier") -> dict[str, Any]:
        params = {}
        for k, v in self.params_.items():
            if not isinstance(v, _SCALARS):
                raise StructureError(f"{where}.params.{k}", f"{type(v).__name__} cannot be "
                                     "saved without pickle; use plain-valued parameters")
            params[k] = v
        d: dict[str, Any] = {"type": self.type_, "params": params, "x": self.x_.copy(),
                             "y": self.y_.copy()}
        if isinstance(self.fitted_, LinearClassifierMixin):
            d["coef"] = np.array(self.fitted_.coef_, dtype=float)
            d["intercept"] = np.array(self.fitted_.intercept_, dtype=float).reshape(-1)
            d["classes"] = np.asarray(self.fitted_.classes_, dtype=int)
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], where: str = "classifier") -> TransitionClassifier:
        """Inverse of :meth:`to_dict`; :class:`StructureError` names a bad field."""
        if not isinstance(d, Mapping):
            raise StructureError(where, "expected an object")
        name, params = d.get("type"), d.get("params")
        if not isinstance(name, str):
            raise StructureError(f"{where}.type", f"expected a string, got {name!r}")
        if not isinstance(params, Mapping) or not all(
                isinstance(v, _SCALARS) for v in params.values()):
            raise StructureError(f"{where}.params", "expected an object of plain values")
        try:
            x = np.array(d.get("x"), dtype=float)
            y = np.array(d.get("y"))
        except (TypeError, ValueError):
            raise StructureError(f"{where}.x", "not a numeric array") from None
        if x.ndim != 2 or y.ndim != 1 or len(x) != len(y) or len(y) == 0:
            raise StructureError(f"{where}.x", f"x {x.shape} and y {y.shape} are not (n, d) "
                                 "and (n,)")
        if not np.all(np.isfinite(x)):
            raise StructureError(f"{where}.x", "is not finite")
        if not np.issubdtype(y.dtype, np.integer):
            raise StructureError(f"{where}.y", "expected integer node ids")
        klass = _estimator_class(name, where)
        try:
            est = klass(**params)
        except TypeError as err:
            raise StructureError(f"{where}.params", str(err)) from None
        obj = cls(est)
        obj.x_, obj.y_ = x, y.astype(int)
        obj.classes_ = np.unique(obj.y_)
        obj.type_, obj.params_ = name, dict(params)
        if len(obj.classes_) == 1:
            obj.fitted_ = None
        elif "coef" in d:
            coef = np.array(d["coef"], dtype=float)
            intercept = np.array(d["intercept"], dtype=float).reshape(-1)
            classes = np.asarray(d.get("classes"))
            rows = 1 if len(classes) == 2 else len(classes)
            if not np.array_equal(classes, obj.classes_):
                raise StructureError(f"{where}.classes", f"{classes.tolist()} differ from the "
                                     f"labels {obj.classes_.tolist()}")
            if coef.shape != (rows, x.shape[1]) or intercept.shape != (rows,):
                raise StructureError(f"{where}.coef", f"coef {coef.shape} / intercept "
                                     f"{intercept.shape}, expected ({rows}, {x.shape[1]})")
            est.coef_, est.intercept_, est.classes_ = coef, intercept, classes.astype(int)
            est.n_features_in_ = x.shape[1]
            obj.fitted_ = est
        else:
            try:
                obj.fitted_ = est.fit(obj.x_, obj.y_)
            except ValueError as err:
                raise StructureError(f"{where}.params", str(err)) from None
        return obj
