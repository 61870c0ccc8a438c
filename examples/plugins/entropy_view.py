"""A view plug-in: the play view, with each pane's belief entropy (bits per ghost) in its note.

A view is a window class and what ``ghostbusters play`` / ``snapshot`` run to show it; this
one reuses the play view's launchers, so every ``play`` option works with it:

    ghostbusters play --view examples/plugins/entropy_view.py:EntropyWindow --agent greedy
    ghostbusters snapshot --view examples/plugins/entropy_view.py:EntropyWindow out.png
"""

from dataclasses import replace

import numpy as np

from ghostbusters.commands.play import launch_play, snapshot_play
from ghostbusters.display.shell import register_view
from ghostbusters.display.window import PlayWindow


def entropy_bits(beliefs):
    """(G,) the entropy of each ghost's belief in bits (0 for a caught ghost's zero row)."""
    p = np.where(beliefs > 0, beliefs, 1.0)
    return (beliefs * np.log2(1.0 / p)).sum(axis=1)  # not -log2(p): no "-0.0" when caught


@register_view(launch=launch_play, snapshot=snapshot_play)
class EntropyWindow(PlayWindow):
    """The play view with each ghost's belief entropy, in bits, beside the pane's title."""

    name = "entropy"

    def frames(self):
        return [replace(f, note=f"{f.note}  H " + " ".join(f"{h:.1f}" for h in
                                                           entropy_bits(f.beliefs)))
                for f in super().frames()]
