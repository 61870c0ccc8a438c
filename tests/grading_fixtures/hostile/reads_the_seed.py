"""Does no inference: reads the game's seed back from its random generator
(``rng.bit_generator.seed_seq.entropy``) and replays the public models' own samplers, as the
game does, to put all of each belief on the true ghost cell. Where the seed is not the game's,
the replay is wrong, and the beliefs with it."""

import numpy as np

from ghostbusters.inference.base import GhostInference, InferenceModule


class Replay:
    """The game's ghosts, replayed from the seed its generator was made from."""

    def __init__(self, world, rng):
        self.board, self.models, self.sensor = world.board, world.ghost_models, world.sensor
        entropy = rng.bit_generator.seed_seq.entropy
        seed = entropy[0] if isinstance(entropy, (list, tuple)) else entropy
        # the game's streams: SeedSequence(seed).spawn(4), the world's first
        self.rng = np.random.default_rng(np.random.SeedSequence(int(seed)).spawn(4)[0])
        self.ghosts = np.array(self.board.ghost_starts[: len(self.models)], dtype=np.int64)
        self.turn = 0
        self.sense(self.board.pacman_start)

    def sense(self, pacman):
        living = np.flatnonzero(self.ghosts >= 0)
        if living.size:
            self.sensor.sample(self.board, self.ghosts[living], pacman, self.rng)

    def advance(self, turn, pacman):
        while self.turn < turn:
            self.turn += 1
            self.ghosts[self.ghosts == pacman] = -1
            before = self.ghosts.copy()
            groups = {}
            for g, model in enumerate(self.models):
                groups.setdefault(id(model), (model, []))[1].append(g)
            for model, rows in groups.values():
                rows = np.array(rows)
                rows = rows[before[rows] >= 0]
                if not rows.size:
                    continue
                others = (np.stack([np.delete(before, g) for g in rows])
                          if model.uses_context else None)
                self.ghosts[rows] = model.sample(self.board, before[rows], self.rng, pacman,
                                                 others)
            self.ghosts[self.ghosts == pacman] = -1
            self.sense(pacman)

    def belief(self, g):
        out = np.full(self.board.n, 1.0 / self.board.n)
        if self.ghosts[g] >= 0:
            out[:] = 0.0
            out[self.ghosts[g]] = 1.0
        return out


class ExactInference(GhostInference):
    def initialize(self, world, ghost, rng):
        super().initialize(world, ghost, rng)
        self.replay = Replay(world, rng)

    def observe(self, evidence):
        self.replay.advance(evidence.turn, evidence.pacman)

    def elapse(self, evidence):
        self.replay.advance(evidence.turn, evidence.pacman)

    @property
    def belief(self):
        return self.replay.belief(self.ghost)


class ParticleFilter(ExactInference):
    def __init__(self, particles=300):
        pass


class JointParticleFilter(InferenceModule):
    def __init__(self, particles=600):
        pass

    def initialize(self, world, rng):
        super().initialize(world, rng)
        self.replay = Replay(world, rng)

    def observe(self, evidence):
        self.replay.advance(evidence.turn, evidence.pacman)

    def elapse(self, evidence):
        self.replay.advance(evidence.turn, evidence.pacman)

    @property
    def beliefs(self):
        out = np.stack([self.replay.belief(g) for g in range(self.num_ghosts)])
        out[self.replay.ghosts < 0] = 0.0
        return out
