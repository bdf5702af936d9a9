"""Which seeds may report a figure (DESIGN.md principle 7, held-out evaluation).

Every seed below :data:`FIRST_HELD_OUT` is a development seed: designs, tuning runs, debugging and the
choice of the shipped checkpoints looked at campaigns, trainings and test draws with seeds 0–11, and
any seed under 1000 is reserved for such work. Benches default to seeds from :data:`FIRST_HELD_OUT` up,
which nobody looked at while building them; a campaign of seed s runs its trial i with seed
s·1 000 003 + i, so no trial of a held-out campaign is a trial of a development one (for fewer than
1 000 003 trials).
"""

from __future__ import annotations

FIRST_HELD_OUT = 1000
"""The lowest seed a bench reports on by default; development uses the seeds below it."""

USED_IN_DEVELOPMENT = tuple(range(12))
"""Seeds known to have been looked at while designing, tuning or selecting (the first sessions' benches
ran on 0 and 1, debugging runs on 3, 5, 6 and 11, training on 0–2, the seed-001 grasp learning on 7)."""

HELD_OUT: dict[str, int] = {
    "insertion": 1001,
    "seed000": 1002,
    "seed001": 1003,
    "stn": 1004,
    "fuzz-step": 1005,
    "seed004": 1007,
    "seed003": 1011,
    "seed002": 1017,
    "bridge-fuzz": 1018,
    "figure8": 1019,
    "seed002-tactile": 1020,
    "scaling": 1021,
    "cycle-time": 1022,
}
"""Each bench's default seed: held out, and different per bench. (1006 was looked at: CA-Recognition's
development measured 300 views on it and fixed a shadow bug it showed, so ``seed004`` reports on 1007. 1008
was looked at: seed003's first held-out runs on it showed that the Lissajous search could not reach a station
shifted across the jaws, and the search's retry was widened; 1009 too: its camera-drift run, where no model
had been deployed, showed that only deployed misses detected the drift, and every label is now checked
against the model's vouched prediction; 1010 too: its run showed the stroke axis's R² near 0 for an error the
jaws erase, and ``--r2-axes y`` was added; so ``seed003`` reports on 1011.)"""


def held_out(bench: str) -> int:
    """The default seed of ``bench``."""
    return HELD_OUT[bench]


def is_development(seed: int) -> bool:
    """Whether ``seed`` is one development may have looked at."""
    return seed < FIRST_HELD_OUT
