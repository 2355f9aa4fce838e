"""The report's glossary: every metric it shows, with its rule (from docs/identification.md, section 22)."""

from __future__ import annotations

import html
from collections.abc import Mapping
from typing import Any


def glossary_entries(k: Any = None, tolerance_s: Any = None) -> list[tuple[str, str]]:
    """(term, rule) for every metric of the report; ``k`` and ``tolerance_s`` the evaluation's values."""
    k_text = f"k = {k}" if k is not None else "k"
    tol = f"{tolerance_s} s" if tolerance_s is not None else "the tolerance"
    return [
        ("Matching score", ("M_i = |t ∩ g_i| / |g_i| for true segment g_i and the found segment t overlapping it "
         "most; averaged per action over all true segments, then over actions (as the paper's tables). It "
         "depends on the segmentation only and rewards under-segmentation (one segment over everything scores "
         "100), so read it beside the segments found / true, the edit score and F1@k.")),
        ("Pr / Rec / F1, the paper's way", ("For action i, the retrieved list holds the segments by distance to "
         "i's prototype; P = its first n_occ,i members (ties with the n_occ,i-th distance kept; the whole list "
         "if shorter). Pr = TP / |P|, Rec = TP / n_occ,i, F1 their harmonic mean; n_occ,i = the evaluated "
         "segments whose true action (the true segment a found one overlaps most) is i. Averages: the mean "
         "of each column over the actions.")),
        ("R-precision, retrieved lists and k", ("The paper's precision is an R-precision: the top R = n_occ,i "
         f"of a class's retrieved list. {k_text}, the occurrences of the most frequent action, caps every "
         "retrieved list.")),
        ("Exclusive Pr / Rec / F1", ("Every segment assigned to one action only: Pr = TP / segments assigned to "
         "the action, Rec = TP / n_occ,i (classification_exclusive in the JSON).")),
        ("f1-only baseline", ("The classification of Despinoy et al.: the same k-NN on the kinematic features f1 "
         "alone, without the fluents f2, f3.")),
        ("Edit score", ("Lea et al.: 100 (1 − Levenshtein(merged identified labels, merged true labels) / the "
         "longer length), per recording, averaged. It scores the order of actions, not their times.")),
        ("F1@{10, 25, 50}", ("MS-TCN's segmental F1: an identified run is a true positive when its best IoU with "
         "a not yet matched true segment of its label reaches 10, 25 or 50 %; counts summed over recordings.")),
        ("Boundary precision / recall", (f"Found changepoints matched one-to-one to true boundaries within {tol} "
         "(closest first); true boundaries are the labels' starts and ends inside the trace, merged within "
         "0.1 s. Precision = matched / found, recall = matched / true.")),
        ("Label-free groups", ("Unsupervised mode uses no labels; its groups are named after actions only for "
         "evaluation, by the best one-to-one matching to the true actions.")),
    ]


def glossary_section(evaluation: Mapping[str, Any] | None = None) -> str:
    """The glossary as an HTML section (``id='glossary'``, a ``dl.glossary``)."""
    ev = evaluation or {}
    entries = glossary_entries(ev.get("k"), (ev.get("boundary") or {}).get("tolerance_s"))
    items = "".join(f"<dt>{html.escape(t)}</dt><dd>{html.escape(r)}</dd>" for t, r in entries)
    return ("<h2 id='glossary'>Glossary: what each number means</h2>"
            f"<dl class='glossary'>{items}</dl><p class='cap'>All scores are percentages; rules from "
            "docs/identification.md (metrics' rules).</p>")
