"""The cross-validation's folds (issue #32): leave whole paired takes out, one BEAT2 and one ZEGGS
take in each fold. Fold A is the split every shipped model so far trained on
(corpus_build.VAL_FILES); fold B holds out the other two paired takes and trains on A's.
A ZEGGS take's mirror goes with it (corpus_build.assign_splits keeps a take's group together)."""
from __future__ import annotations

from .corpus_build import VAL_FILES

FOLDS: dict[str, frozenset[str]] = {
    "A": frozenset(VAL_FILES),
    "B": frozenset({"2_scott_0_1_1", "001_Neutral_0_x_1_0"}),
}


def held_out(fold: str) -> frozenset[str]:
    if fold not in FOLDS:
        raise ValueError(f"fold {fold!r}: expected one of {', '.join(FOLDS)}")
    return FOLDS[fold]


def paired_takes() -> frozenset[str]:
    """Every paired take some fold holds out (each is held out by exactly one)."""
    return frozenset().union(*FOLDS.values())
