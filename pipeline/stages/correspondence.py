"""The correspondence stage: which map of each keyframe becomes which of the next, to
correspondence.json (the film's map chain; see pipeline/maths/sequence.py)."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np

from ..formats.correspondence_json import json_width, write_correspondence
from ..formats.errors import InputError
from ..maths.correspondence import COARSE, ScoredPairing, choose_pairing
from ..maths.sequence import (build_sequence, explicit_pairing, extend_chain,
                              geometric_pairing, padded)

if TYPE_CHECKING:
    from ..engine.runner import Pipeline

__all__ = ["compute_correspondence"]


def _record(scored: ScoredPairing) -> dict:
    return {"pairs": [list(p) for p in scored.pairing], "cost": round(scored.cost, 9),
            "width": json_width(scored.width),
            "connected_share": round(scored.connected_share, 4)}


def _describe_width(width: float) -> str:
    if width == np.inf:
        return "connected everywhere"
    if width < 0:
        return "no connected route"
    return f"widest connected route {width:.3f}"


def _check_closing(run: "Pipeline", chain: np.ndarray) -> None:
    """In a loop, a written correspondence for the closing segment must be the one the others
    imply: every map returns to its place in keyframe 0."""
    config = run.config
    written = config.correspondences()[-1]
    if not isinstance(written, list):
        return
    last = len(config.keyframes) - 1
    implied = {}
    for i in range(chain.shape[1]):
        implied.setdefault(int(chain[last, i]), int(chain[0, i]))
    wanted = [implied[a] for a in range(config.keyframes[last].n_maps)]
    if any(written[a] != implied[a] for a in implied):
        raise InputError(config.file, f"correspondence[{config.segments - 1}]", "in a loop "
                         "the closing segment returns every map to its place in keyframe 0, "
                         f"so it must be {wanted}", written)


def compute_correspondence(run: "Pipeline") -> None:
    config = run.config
    keyframes = list(config.keyframes)
    modes = config.correspondences()
    free = len(keyframes) - 1            # the closing segment of a loop is not chosen
    history = np.arange(keyframes[0].n_maps)[None]
    pairings, segments = [], []
    started = time.time()
    coarse = min(COARSE, config.locus.resolution)
    for k in range(free):
        current, target = padded(keyframes[k], history[k]), keyframes[k + 1]
        record = {"segment": k, "from": keyframes[k].name, "to": target.name,
                  "mode": modes[k] if isinstance(modes[k], str) else "written"}
        if modes[k] == "auto":
            closing = config.loop and k == free - 1
            choice = choose_pairing(keyframes, history, k, closing=closing,
                                    tolerance=config.locus.tolerance,
                                    extra_turns=config.extra_turns, coarse=coarse)
            pairing = choice.chosen.pairing
            same = choice.chosen.pairing == choice.geometric.pairing
            with_closing = " with the closing segment" if closing else ""
            reason = (f"{_describe_width(choice.chosen.width)}{with_closing} on a {coarse} x "
                      f"{coarse} locus, of {choice.considered} pairings scored as far as "
                      f"{len(choice.scored)}; "
                      + ("the geometric pairing" if same else
                         f"the geometric pairing has {_describe_width(choice.geometric.width)}"))
            record.update(reason=reason, chosen=_record(choice.chosen),
                          geometric=_record(choice.geometric),
                          candidates=[_record(s) for s in choice.scored])
            run.say(f"correspondence {k} ({keyframes[k].name} -> {target.name}): "
                    f"{' '.join(f'{i}>{j}' for i, j in pairing)}: {reason}")
        elif modes[k] == "geometric":
            pairing = geometric_pairing(current, target)
        else:
            pairing = explicit_pairing(current, target, history[k], modes[k])
        record["pairing"] = [list(p) for p in pairing]
        history = extend_chain(history, pairing)
        pairings.append(pairing)
        segments.append(record)
    sequence = build_sequence(keyframes, pairings, loop=config.loop,
                              extra_turns=config.extra_turns, name=config.name)
    if config.loop:
        _check_closing(run, sequence.chain.index)
    write_correspondence(run.ws.correspondence_json, {
        "maps": sequence.n_maps, "pairings": [[list(p) for p in q] for q in pairings],
        "chain": sequence.chain.index.tolist(), "segments": segments,
        "seconds": round(time.time() - started, 3)})
