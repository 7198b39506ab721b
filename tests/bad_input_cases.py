"""The bad-input catalogue: every case docs/bad-inputs.md lists, and the page's preamble.

``tests/test_inputs.py`` runs each case through the command line and writes or checks the page
from what the commands print (``AUV_FORMATION_WRITE_CATALOGUE=1``). A new case is one line here.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Case:
    """One bad input: what a user types, the files already there, and a fragment of the reply."""

    what: str
    argv: tuple[str, ...]
    expect: str
    files: tuple[tuple[str, str | bytes], ...] = ()  # (path, content) present before the command
    env: tuple[tuple[str, str], ...] = ()  # environment variables set for the command


CASES = (
    Case("a delay bound whose history outgrows the memory bound",
         ("simulate", "--delay", "1.8e5", "--duration", "2e5"),
         "delay.tau: got 180000 s: a delay bound of 180000 s keeps 3600001 ticks"),
    Case("an episode whose history outgrows the memory bound (delay longer than the episode)",
         ("simulate", "--delay", "1e7", "--duration", "2e5"),
         "scenario.duration: got 200000 s: with a delay bound of 1e+07 s the channel keeps "
         "4000001 ticks"),
    Case("the 48-vehicle fleet with a long delay",
         ("simulate", "--scenario", "remus-hybrid", "--delay", "2e4", "--duration", "3e4"),
         "delay.tau: got 20000 s"),
    Case("a delay whose tick count cannot be represented", ("simulate", "--delay", "1e300"),
         "delay.tau: got 1e+300 s: a delay bound of 1e+300 s is 2e+301 ticks of 0.05 s; "
         "allowed: at most 2**53"),
    Case("a sweep delay whose tick count cannot be represented",
         ("evaluate", "--delays", "1e300", "--seeds", "1"), "delay.tau: got 1e+300 s"),
    Case("a sound speed that makes the delay unrepresentable",
         ("simulate", "--scenario", "sound.toml"), "delay.sound_speed: got 1e-300: a delay bound",
         files=(("sound.toml", 'name = "sound"\n[delay]\nkind = "acoustic"\n'
                               'sound_speed = 1e-300\n'),)),
    Case("a communication period whose tick count cannot be represented",
         ("simulate", "--scenario", "period.toml"),
         "scenario.period: got 1e+300 s, 1e+301 ticks of 0.1 s; allowed: a period of at most",
         files=(("period.toml", 'name = "period"\nperiod = 1e300\n'),)),
    Case("a switching dwell shorter than the tick", ("simulate", "--scenario", "dwell.toml"),
         "topology.mean_dwell: got 0.001 s with dt 0.1 s; allowed: at least dt",
         files=(("dwell.toml", 'name = "dwell"\n[topology]\nswitching = "random"\n'
                               'mean_dwell = 0.001\n'),)),
    Case("a vehicle state delay longer than the history bound",
         ("simulate", "--scenario", "lag.toml"),
         "state_delay: got [1e+300] s, up to 2e+301 steps",
         files=(("lag.toml", 'name = "lag"\nmodel = "delayed_nonlinear"\n[vehicle]\n'
                             'state_delay = [1e300]\n'),)),
    Case("a sweep past the bound on its size", ("evaluate", "--seeds", "100000000"),
         "sweep: got 21,000,000,000 episodes (7 policies x 2 scenarios x 5 delays x 3 "
         "topologies x 100,000,000 seeds); allowed: at most MAX_JOBS = 1,000,000"),
    Case("a seed past numpy's seeds", ("evaluate", "--seed-list", "18446744073709551616"),
         "seeds: got [18446744073709551616]; allowed: integers in 0..2**63 - 1"),
    Case("an unknown simulator backend in the environment", ("simulate", "--duration", "1"),
         "AUV_FORMATION_BACKEND: got 'bogus'; allowed: numpy, numba (any case)",
         env=(("AUV_FORMATION_BACKEND", "bogus"),)),
    Case("zero kernel threads in the environment", ("simulate", "--duration", "1"),
         "AUV_FORMATION_THREADS: got '0'; allowed: an integer in 1..1024",
         env=(("AUV_FORMATION_THREADS", "0"),)),
    Case("a kernel thread count that is not a number", ("simulate", "--duration", "1"),
         "AUV_FORMATION_THREADS: got 'abc'; allowed: an integer in 1..1024",
         env=(("AUV_FORMATION_THREADS", "abc"),)),
    Case("more steps than the episode bound", ("simulate", "--duration", "1e7"),
         "scenario.duration: got 1e+07 s at dt 0.05 s, 2e+08 steps; allowed: at most 1e+07"),
    Case("dt larger than the episode", ("simulate", "--duration", "0.01"),
         "scenario.dt: got 0.05 s with duration 0.01 s; allowed: dt <= duration"),
    Case("neighbour slots beyond the other nodes", ("simulate", "--scenario", "slots.toml"),
         "scenario.neighbour_slots: got 1000000; allowed: an integer in 1..4",
         files=(("slots.toml", 'name = "slots"\nn_followers = 4\nneighbour_slots = 1000000\n'),)),
    Case("a bool where an integer belongs", ("simulate", "--scenario", "bool.toml"),
         "scenario.n_followers: got True; allowed: an integer in 1..10000",
         files=(("bool.toml", 'name = "bool"\nn_followers = true\n'),)),
    Case("a bool where a number belongs", ("simulate", "--scenario", "booldt.toml"),
         "scenario.dt: got True; allowed: a finite number > 0",
         files=(("booldt.toml", 'name = "booldt"\ndt = true\n'),)),
    Case("a scenario name that is not a string", ("simulate", "--scenario", "name.toml"),
         "scenario.name: got 3; allowed: a string", files=(("name.toml", "name = 3\n"),)),
    Case("a description that is a table", ("simulate", "--scenario", "desc.toml"),
         "scenario.description: got {'a': 1}; allowed: a string",
         files=(("desc.toml", 'name = "desc"\n[description]\na = 1\n'),)),
    Case("a delay range of one number", ("simulate", "--scenario", "tau.toml"),
         "randomisation.tau_range: got 0.5; allowed: a list of 2 numbers",
         files=(("tau.toml", 'name = "tau"\n[randomisation]\ntau_range = 0.5\n'),)),
    Case("a delay range as a string", ("simulate", "--scenario", "taus.toml"),
         "randomisation.tau_range: got '0 1'; allowed: a list of 2 numbers",
         files=(("taus.toml", 'name = "taus"\n[randomisation]\ntau_range = "0 1"\n'),)),
    Case("formation offsets of strings", ("simulate", "--scenario", "offs.toml"),
         "formation.offsets: got [['a', 'b', 'c']]; allowed: a list of lists of 3 numbers",
         files=(("offs.toml", 'name = "offs"\n[formation]\noffsets = [["a", "b", "c"]]\n'),)),
    Case("ragged formation offsets", ("simulate", "--scenario", "ragged.toml"),
         "formation.offsets: got [[1, 2, 3], [1, 2]]; allowed: a list of lists of 3 numbers",
         files=(("ragged.toml", 'name = "ragged"\n[formation]\noffsets = [[1, 2, 3], [1, 2]]\n'),)),
    Case("a depth spacing as a string", ("simulate", "--scenario", "depth.toml"),
         "formation.depth_spacing: got '1'; allowed: a number",
         files=(("depth.toml", 'name = "depth"\n[formation]\ndepth_spacing = "1"\n'),)),
    Case("a random graph's edge probability as a string", ("simulate", "--scenario", "p.toml"),
         "topology.p: got '0.5'; allowed: a number",
         files=(("p.toml", 'name = "p"\n[topology]\nkind = "random"\np = "0.5"\n'),)),
    Case("a switching pool as a string", ("simulate", "--scenario", "pool.toml"),
         "topology.switching_pool: got 'ring'; allowed: a list of strings",
         files=(("pool.toml", 'name = "pool"\n[topology]\nswitching = "random"\n'
                              'switching_pool = "ring"\n'),)),
    Case("knn neighbours beyond the other nodes", ("simulate", "--scenario", "knn.toml"),
         "topology.k: got 100 with n_followers 4; allowed: an integer in 1..4",
         files=(("knn.toml", 'name = "knn"\n[topology]\nkind = "knn"\nk = 100\n'),)),
    Case("knn neighbours beyond the other nodes, on the command line",
         ("topology", "--kind", "knn", "--n", "5", "--k", "100"),
         "k: got 100; allowed: an integer in 1..4"),
    Case("a TOML file with a Latin-1 byte", ("simulate", "--scenario", "latin.toml"),
         "latin.toml: byte 0xe9 at offset 11 is not UTF-8; allowed: a UTF-8 TOML file",
         files=(("latin.toml", b'name = "caf\xe9"\n'),)),
    Case("evaluate --out naming a file", ("evaluate", "--seeds", "1", "--out", "afile"),
         "--out: got 'afile', which is a file; allowed: a folder", files=(("afile", "x\n"),)),
    Case("evaluate --out empty", ("evaluate", "--seeds", "1", "--out", ""),
         "--out: got ''; allowed: a folder path ('.' for the current folder)"),
    Case("evaluate with one delay twice (0 and -0)",
         ("evaluate", "--seeds", "1", "--delays", "0", "-0"),
         "delays: got 0.0 more than once; allowed: distinct delays"),
    Case("a demo shorter than its step", ("demo", "--duration", "0.01"),
         "duration: got 0.01 s with dt 0.05 s; allowed: at least one step (duration >= dt)"),
    Case("margin on weights too large", ("margin", "--adjacency", "w.txt"),
         "adjacency: weight 1e+308 at (1, 0); allowed: weights in [0, 1e+06]",
         files=(("w.txt", "0 0\n1e308 0\n"),)),
    Case("margin with a gain too large", ("margin", "--adjacency", "g.txt", "--gamma", "1e308"),
         "gamma: got 1e+308; allowed: a finite gain in (0, 1000]",
         files=(("g.txt", "0 0\n1 0\n"),)),
    Case("margin with a negative seed", ("margin", "--seed", "-1"),
         "argument --seed: got -1; allowed: an integer >= 0"),
    Case("margin with a negative area", ("margin", "--topology", "knn", "--area", "-5"),
         "argument --area: got -5; allowed: a number > 0"),
    Case("margin on a graph too large", ("margin", "--topology", "line", "--n", "10001"),
         "--n: got 10001 nodes; allowed: at most 2001"),
    Case("a graph too large for dense matrices", ("topology", "--kind", "ring", "--n", "100000"),
         "--n: got 100000 nodes; allowed: at most 2000 for this command, which lists every link "
         "and every Laplacian eigenvalue (the library's generators take up to 10001); the graph "
         "alone needs 74.5 GiB"),
    Case("a graph too large to list", ("topology", "--kind", "complete", "--n", "2001"),
         "--n: got 2001 nodes; allowed: at most 2000 for this command"),
    Case("a hybrid fleet too large", ("topology", "--kind", "hybrid", "--clusters", "1000",
                                      "--cluster-size", "1000"),
         "--clusters * --cluster-size + 1: got 1000001 nodes; allowed: at most 2000"),
    Case("an edge probability that can never give a connected graph",
         ("topology", "--kind", "random", "--n", "2000", "--p", "0.0001"),
         "p: got 0.0001 on 2000 nodes: a draw has about 200 edges where a connected graph needs "
         "1999"),
    Case("a negative seed", ("simulate", "--seed", "-1"),
         "argument --seed: got -1; allowed: an integer >= 0"),
    Case("a non-positive area", ("topology", "--kind", "knn", "--area", "-5"),
         "argument --area: got -5; allowed: a number > 0"),
    Case("a manoeuvre whose time series outgrows the memory bound",
         ("maneuver", "--duration", "1e5", "--dt", "0.02"),
         "duration: got 100000 s at dt 0.02 s: 5000001 samples of 1 manoeuvre need 1.2 GiB; "
         "allowed: at most 1 GiB"),
    Case("a demo whose time series outgrows the memory bound", ("demo", "--duration", "20000"),
         "duration: got 20000 s at dt 0.05 s: 400001 samples of 12 manoeuvres need 1.1 GiB"),
    Case("--n where the graph kind fixes the size", ("topology", "--kind", "paper", "--n", "7"),
         "--n: got 7 with --kind paper (a 5-node graph)"),
    Case("--k where the graph kind does not use it", ("topology", "--kind", "star", "--k", "5"),
         "--k: got 5 with --kind star, which does not use it; allowed: --k only with --kind knn"),
    Case("--p where the graph kind does not use it", ("topology", "--kind", "ring", "--p", "0.5"),
         "--p: got 0.5 with --kind ring, which does not use it; allowed: --p only with --kind "
         "random"),
    Case("an ocean current beyond any real one", ("maneuver", "--current-north", "1e6"),
         "--current-north: got 1e+06 m/s; allowed: -5 to 5 m/s"),
    Case("a current whose speed is too large", ("maneuver", "--current-north", "4",
                                                "--current-east", "4"),
         "current: got (4.0, 4.0, 0.0) m/s (north, east, down); allowed: a finite current of "
         "speed at most 5 m/s"),
    Case("a negative step-test duration", ("autopilot", "--duration", "-1"),
         "duration: got -1 s; allowed: 0.05 to 3600 s"),
    Case("a zero step-test duration", ("autopilot", "--duration", "0"),
         "duration: got 0 s; allowed: 0.05 to 3600 s"),
    Case("demo into a folder holding an earlier result", ("demo", "--out", "d"),
         "--out: d/validation.json exists; allowed: --overwrite",
         files=(("d/validation.json", "[]\n"),)),
    Case("demo into a path that is a file", ("demo", "--out", "d.txt"),
         "--out: d.txt is a file; allowed: a folder", files=(("d.txt", "x\n"),)),
    Case("simulate over an earlier run", ("simulate", "--out", "run"),
         "--out: run/trajectories.csv exists; allowed: --overwrite",
         files=(("run/trajectories.csv", "t\n0\n"),)),
    Case("maneuver --csv over an earlier file", ("maneuver", "--csv", "m.csv"),
         "--csv: m.csv exists; allowed: --overwrite to replace it, or another --csv",
         files=(("m.csv", "t\n0\n"),)),
    Case("maneuver --csv into a directory", ("maneuver", "--csv", "folder"),
         "--csv: folder is a directory; allowed: a file path",
         files=(("folder/keep.txt", "x\n"),)),
    Case("maneuver --csv into a missing folder", ("maneuver", "--csv", "missing/m.csv"),
         "--csv: folder missing does not exist"),
    Case("topology --plot over an earlier picture", ("topology", "--plot", "g.png"),
         "--plot: g.png exists; allowed: --overwrite", files=(("g.png", "png\n"),)),
    Case("reproduce-paper over an earlier reproduction", ("reproduce-paper", "--out", "rep"),
         "--out: rep/reproduction.json exists; allowed: --overwrite",
         files=(("rep/reproduction.json", "[]\n"),)),
)


PREAMBLE = """\
# Bad inputs and what they get

Every case below gives one line on stderr and exit status 2, before any work, and changes no
file. The messages are the real ones: `tests/test_inputs.py` runs each command and fails if this
page differs from what the commands print (regenerate it with
`AUV_FORMATION_WRITE_CATALOGUE=1 python -m pytest tests/test_inputs.py -k catalogue`).
The bounds behind them:

- **Channel memory**: at most 2 GiB per world. The channel keeps
  `H = min(ceil(max_delay / dt), max_steps) + 1` ticks of
  `n_nodes * 9 * 8 + max_links * 8 * 2` bytes, with
  `max_links = n_nodes * min(neighbour_slots, n_nodes - 1)` (`Scenario.channel_bytes`). A
  message due after the episode's end never arrives, so a delay longer than the episode
  (`simulate --delay 1e7`) costs no more than the episode itself. The message names the delay
  field (`delay.tau`, `delay.tau_max`, `delay.max_range`, `randomisation.tau_range`) or
  `duration`, whichever sets `H`.
- **Tick counts**: a delay bound (any delay model's, or `randomisation.tau_range`'s) or a
  communication `period` of at most 2^53 ticks (`value / dt`, 4.5e14 s at dt = 0.05 s), the
  largest count a float64 holds exactly; a delay past the episode's end is allowed and never
  arrives. A switching graph's `mean_dwell` is at least `dt`; the Eq. 29 vehicle's
  `state_delay` at most 10^7 integration steps (its state carries that velocity history).
- **Sweeps**: at most 10^6 episodes (`MAX_JOBS`: policies x scenarios x delays x topologies x
  seeds), checked from the counts alone before any job is made; seeds are integers in
  0..2^63 - 1.
- **Environment variables**: `AUV_FORMATION_BACKEND` is numpy or numba (any case, spaces
  ignored); `AUV_FORMATION_THREADS` an integer in 1..1024, checked whenever a world is built.
- **Episode length**: at most 10^7 steps (`duration / dt`), and `dt <= duration`.
- **Graphs**: at most 10,001 nodes in the library (10,000 followers and the leader); the
  generators hold dense (n, n) matrices of 8 n^2 bytes each (74.5 GiB at 100,000 nodes). The
  `topology` command, which lists every link and every Laplacian eigenvalue, takes at most 2000
  (a complete graph of 2000 nodes: 19 s, 1.3 GB, 72 MB of JSON). A random graph whose edge
  probability leaves too few edges for a connected graph is refused instead of redrawn.
- **Delay margins** (`margin`): link weights in [0, 10^6], γ in (0, 1000], at most 2,001 nodes;
  at most 200 running nodes for the Eq. 16 frequency sweep on unequal degrees and for the
  simulated margin (`--form symmetric`, `--no-simulate`).
- **Episode records**: a batch of episodes (`simulate`, each `evaluate` batch) at most 16 GiB by
  `app.simulation.batch_bytes` (the channel, the record of about 0.7 kB per step and world for
  five vehicles, the reference table; `$AUV_FORMATION_BATCH_GIB` sets another bound); `evaluate`
  cuts its batches to fit and refuses a single episode that does not.
- **Neighbour slots**: at most `n_followers`, the other nodes a follower can hear.
- **Integers and numbers**: `true` and `false` are neither, in any field; numpy integers are
  integers.
- **Manoeuvres** (`maneuver`, `demo`): a current speed of at most 5 m/s; time series of at most
  1 GiB. **Step tests** (`autopilot`): one step (0.05 s) to 3600 s. **Seeds**: integers >= 0.
- **Sweep folders**: one `evaluate` per `--out` at a time (a second is refused naming the
  folder and the holder's pid; a killed run's lock is taken over); worker processes end with
  the `evaluate` process whatever signal ends it; `--resume` keeps a row only when it matches the
  digest recorded when it was written (`episodes.digests`), and refuses an edited one.
- **Closed pipes**: `auv-formation ... | head` ends quietly (no message, exit status 141, as a
  command-line tool ended by SIGPIPE).
- **Outputs**: `simulate --out`, `demo --out`, `maneuver --csv`, `topology --plot` and
  `reproduce-paper --out` refuse to replace earlier outputs unless `--overwrite` is given
  (`evaluate` continues an earlier sweep only with `--resume`). Paths are checked before the
  work starts, and write errors name the path given, never the hidden temporary file.

"""
