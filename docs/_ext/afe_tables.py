"""Sphinx directives whose tables are generated from the code at build time, so they cannot drift.

- ``afe-observation`` (option ``:slots: K`` or ``:preset: NAME``): the observation layout, from
  :class:`~auv_formation_env.task.observation.ObservationLayout` and the field table of its
  module's docstring (a field without a documented meaning is a build warning, so an error).
- ``afe-card PRESET``: the environment's summary (import, agents, spaces, step, horizon), from an
  environment built for the preset.
- ``afe-actions PRESET``: the action components per action level, scaled by the preset's values.
- ``afe-rewards PRESET``: reward terms with the preset's weights.
- ``afe-arguments PRESET``: every Scenario field, its value in the preset, its default and its
  documentation.
- ``afe-start PRESET`` and ``afe-ending PRESET``: the starting state, and the termination and
  truncation settings, in words with the preset's values.
- ``afe-presets``: every preset with its description and model.
- ``afe-versions PRESET``: the registered, versioned environment module of the preset.
- ``optional-toctree``: a toctree that lists only the documents that exist.
"""

from __future__ import annotations

import ast
import dataclasses
import importlib
import inspect
import itertools
import math
import re
import textwrap
from pathlib import Path
from typing import ClassVar

from docutils import nodes
from docutils.parsers.rst import directives
from sphinx.directives.other import TocTree
from sphinx.util import logging
from sphinx.util.docutils import SphinxDirective

logger = logging.getLogger(__name__)

#: The reward terms of ``task/reward.py`` (``reward_terms``), as formulas of the true state.
REWARD_FORMULAS = {
    "formation_leader": "−w · ‖p_i − (p_0 + offset_i)‖: distance to the formation slot (m)",
    "formation_neighbours": "−w · mean over true graph neighbours j of "
                            "‖(p_i − p_j) − (offset_i − offset_j)‖ (m)",
    "velocity_consensus": "−w · ‖v_i − f(t)‖ (m/s)",
    "control_effort": "−w · ‖action‖² (normalised action)",
    "near_miss": "−w · [min separation < near_miss_distance]",
    "collision": "−w · [min separation < collision_distance]",
    "success": "+w · [formation error < success_threshold]",
    "formation_progress": "c · (e − γ e′) = γΦ(s′) − Φ(s) with Φ = −c e, e the formation error "
                          "(m): potential-based, the optimal policy unchanged; 0 in v1, "
                          "c = 1/(1 − γ) = 100 in v2",
    "action_rate": "−w · ‖action − previous action‖² (none on an episode's first step); 0 in "
                   "v1, 0.05 in v2",
    "progress_discount": "γ of formation_progress (not a term: it goes with the learner's "
                         "discount)",
}


# -- small helpers -------------------------------------------------------------------------------

def _cell(value) -> nodes.entry:
    entry = nodes.entry()
    if isinstance(value, nodes.Node):
        entry += value
    else:
        entry += nodes.paragraph(text=str(value))
    return entry


def rich(text: str) -> nodes.paragraph:
    """Plain text with ``literal`` spans, as docstrings write them."""
    out = nodes.paragraph()
    for k, part in enumerate(re.split(r"``(.+?)``", text)):
        out += nodes.literal(text=part) if k % 2 else nodes.Text(part)
    return out


def code(text) -> nodes.paragraph:
    return nodes.paragraph("", "", nodes.literal(text=str(text)))


def table(headers: list[str], rows: list[list], widths: list[int] | None = None) -> nodes.table:
    """A docutils table of plain-text (or node) cells."""
    widths = widths or [1] * len(headers)
    tgroup = nodes.tgroup(cols=len(headers))
    for width in widths:
        tgroup += nodes.colspec(colwidth=width)
    head = nodes.thead()
    row = nodes.row()
    for header in headers:
        row += _cell(header)
    head += row
    tgroup += head
    body = nodes.tbody()
    for values in rows:
        row = nodes.row()
        for value in values:
            row += _cell(value)
        body += row
    tgroup += body
    out = nodes.table(classes=["afe-generated"])
    out += tgroup
    return out


def _scenario_module():
    return importlib.import_module("auv_formation_env.task.scenario")


def preset(name: str):
    presets = _scenario_module().PRESETS
    if name not in presets:
        raise ValueError(f"preset {name!r} unknown; known: {', '.join(presets)}")
    return presets[name]


def number(value: float) -> str:
    return f"{value:g}"


def span(part: slice) -> str:
    """``3`` or ``4–5``: the indices of a slice."""
    last = part.stop - 1
    return str(part.start) if last == part.start else f"{part.start}–{last}"


def describe_delay(d) -> str:
    """A registered delay model in words; models the docs do not know by their fields."""
    get = lambda name: number(getattr(d, name))  # noqa: E731
    if d.kind == "none":
        return "no delay"
    if d.kind == "constant":
        return f"constant delay τ = {get('tau')} s"
    if d.kind == "uniform":
        return f"delay uniform in [{get('tau_min')}, {get('tau_max')}] s per message"
    if d.kind == "per_link":
        return f"delay per link in [{get('tau_min')}, {get('tau_max')}] s"
    if d.kind == "acoustic":
        return (f"acoustic delay (distance / {get('sound_speed')} m/s + {get('message_bits')} "
                f"bits / {get('bit_rate')} bit/s + {get('processing')} s, lost beyond "
                f"{get('max_range')} m)")
    return f"{d.kind} delay ({short(d)})"


def conditions(s) -> str:
    """The graph, delay and loss of a scenario in words, with what is drawn per episode."""
    t, d, loss, r = s.topology, s.delay, s.loss, s.randomisation
    graph = t.kind
    if r.topology_kinds:
        graph = f"drawn per episode from {', '.join(r.topology_kinds)}"
    if t.kind == "hybrid":
        graph = f"hybrid, {t.clusters} clusters of {t.cluster_size}"
    if t.switching != "none":
        graph += (f", switching ({t.switching}) among {', '.join(t.switching_pool)} every "
                  f"{number(t.mean_dwell)} s on average")
    delay = describe_delay(d)
    if r.delay_kinds:
        low, high = r.tau_range
        delay = (f"delay drawn per episode ({', '.join(r.delay_kinds)}, bound "
                 f"U({number(low)}, {number(high)}) s)")
    lost = {"none": "no loss", "bernoulli": f"Bernoulli loss p = {number(getattr(loss, 'p', 0))}",
            "gilbert_elliott": "Gilbert-Elliott (bursty) loss"}.get(loss.kind, short(loss))
    if r.loss_range[1] > 0:
        kinds = ", ".join(r.loss_kinds) if r.loss_kinds else "Bernoulli"
        lost = f"{kinds} loss, mean ~ U({number(r.loss_range[0])}, {number(r.loss_range[1])})"
    sends = "" if s.period is None else f"; sends every {number(s.period)} s ({s.phase})"
    return f"{graph}; {delay}; {lost}{sends}"


def short(value) -> str:
    """A compact repr: for a dataclass, only the fields that differ from its defaults."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        default = type(value)()
        changed = [f"{f.name}={getattr(value, f.name)!r}" for f in dataclasses.fields(value)
                   if getattr(value, f.name) != getattr(default, f.name)]
        return f"{type(value).__name__}({', '.join(changed)})"
    return repr(value)


# -- documentation of fields, read from the source -------------------------------------------------

def _attribute_docstrings(cls) -> dict[str, str]:
    """Docstrings written under each field (``x: int = 0`` then a string literal)."""
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    except (OSError, TypeError):
        return {}
    body = tree.body[0].body
    out = {}
    for node, after in itertools.pairwise(body):
        if (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)
                and isinstance(after, ast.Expr) and isinstance(after.value, ast.Constant)
                and isinstance(after.value.value, str)):
            out[node.target.id] = " ".join(inspect.cleandoc(after.value.value).split())
    return out


def _attributes_section(cls) -> dict[str, str]:
    """The Google-style ``Attributes:`` section of the class docstring; an entry naming several
    fields (``a, b: ...``) documents each of them."""
    doc = inspect.getdoc(cls) or ""
    match = re.search(r"^Attributes:\n((?:[ \t]+.*\n?|\n)+)", doc, flags=re.M)
    if not match:
        return {}
    out, names, text = {}, [], []

    def flush():
        for name in names:
            out[name] = " ".join(" ".join(text).split())

    for line in match.group(1).splitlines():
        head = re.match(r"^ {4}([\w, ]+):\s*(.*)$", line)
        if head and not line.startswith(" " * 5):
            flush()
            names = [n.strip() for n in head.group(1).split(",")]
            text = [head.group(2)]
        elif line.strip():
            # "period: ... phase: none or tdma." keeps both on one line
            text.append(line.strip())
    flush()
    # "period: ... every step. phase: none or tdma." documents two fields in one entry
    for name, text in list(out.items()):
        parts = re.split(r"(?<=\.)\s+([a-z_]+):\s", text)
        out[name] = parts[0]
        for other, rest in zip(parts[1::2], parts[2::2], strict=True):
            out.setdefault(other, rest)
    return out


def field_docs(cls) -> dict[str, str]:
    docs = _attributes_section(cls)
    docs.update(_attribute_docstrings(cls))
    return docs


def observation_meanings() -> dict[str, str]:
    """Meaning of each observation field, from the table in ``task/observation.py``'s
    docstring."""
    doc = importlib.import_module("auv_formation_env.task.observation").__doc__ or ""
    out, last = {}, None
    for line in doc.splitlines():
        field = re.match(r"^\s*([a-z_]+)\s+(\d+)\s+(\S.*)$", line)
        if field:
            last = field.group(1)
            out[last] = field.group(3).strip()
        elif last and re.match(r"^\s{30,}\S", line):
            out[last] += " " + line.strip()
        elif not line.strip() or line.startswith("="):
            last = None
    return out


# -- directives ---------------------------------------------------------------------------------

class PresetDirective(SphinxDirective):
    required_arguments = 1
    has_content = False

    @property
    def scenario(self):
        return preset(self.arguments[0])

    def run(self):
        try:
            return self.build()
        except Exception as error:  # a generated table that cannot be built fails the build
            logger.warning(f"{self.name} {self.arguments[0]}: {error}",
                           location=self.get_location())
            return []


class ObservationTable(SphinxDirective):
    """``afe-observation`` with ``:slots: K`` or ``:preset: NAME``."""

    option_spec: ClassVar[dict] = {"slots": directives.positive_int, "preset": directives.unchanged}

    def run(self):
        obs = importlib.import_module("auv_formation_env.task.observation")
        slots = self.options.get("slots")
        if "preset" in self.options:
            slots = preset(self.options["preset"]).neighbour_slots
        layout = obs.ObservationLayout(slots or 1)
        meanings = observation_meanings()
        rows = []
        for name, part in layout.own.items():
            rows.append([code(name), span(part), part.stop - part.start,
                         rich(self._meaning(meanings, name))])
        base, size = layout.own_size, layout.slot_size
        for name, part in layout.slot.items():
            rows.append([code(f"slot k: {name}"), f"{base} + {size}k + {span(part)}",
                         part.stop - part.start, self._meaning(meanings, name)])
        caption = nodes.paragraph(
            text=f"K = {layout.slots} neighbour slots: {layout.own_size} + {size} K = "
                 f"{layout.size} float64 entries per agent (slot k = 0 … {layout.slots - 1}, in "
                 "increasing sender order, the leader first). Generated from ObservationLayout.")
        return [caption, table(["field", "index", "size", "meaning"], rows, [3, 3, 1, 8])]

    def _meaning(self, meanings: dict[str, str], name: str) -> str:
        if name not in meanings:
            logger.warning(f"observation field {name!r} has no meaning in the docstring table "
                           "of task/observation.py", location=self.get_location())
            return ""
        return meanings[name]


class EnvironmentCard(PresetDirective):
    """``afe-card PRESET``: the Gymnasium-style summary table of an environment page."""

    def build(self):
        import auv_formation_env as afe
        from auv_formation_env.envs import ENVIRONMENTS

        s = self.scenario
        module = max((m for m, (p, _) in ENVIRONMENTS.items() if p == s.name),
                     key=lambda m: ENVIRONMENTS[m][1])
        env = afe.parallel_env(s.name)
        agent = env.possible_agents[0]
        agents = env.possible_agents
        names = (f"{agents[0]} … {agents[-1]}" if len(agents) > 2 else ", ".join(agents))
        steps = round(s.duration / s.dt)
        rows = [
            ["Preset", code(s.name)],
            ["Import", code(f"from auv_formation_env.envs import {module}")],
            ["Environment name", code(env.metadata["name"])],
            ["Agents", f"{len(agents)} ({names})"],
            ["Action space", code(repr(env.action_space(agent)))],
            ["Observation space", code(f"Box(shape={env.observation_space(agent).shape}, "
                                       f"dtype={env.observation_space(agent).dtype})")],
            ["Vehicle model / action level", f"{s.model} / {s.action_level}"],
            ["Step, horizon", f"dt = {number(s.dt)} s, {number(s.duration)} s "
                              f"({steps} steps, then truncation)"],
            ["Graph, delay, loss", conditions(s)],
            ["Render modes", ", ".join(env.metadata["render_modes"])],
        ]
        env.close()
        return [table(["", ""], rows, [2, 7])]


class ActionTable(PresetDirective):
    """``afe-actions PRESET``: action components per level, with this preset's scales."""

    def build(self):
        s = self.scenario
        fleet = importlib.import_module("auv_formation_env.task.actions")
        acc = number(s.max_acceleration)
        rows = [
            ["acceleration", "0, 1, 2", f"a = action × {acc} m/s² (north, east, down)",
             self._acceleration_use(s.model, fleet.LEAD_TIME)],
        ]
        if s.model in ("double_integrator", "delayed_nonlinear"):
            rows.append(["velocity", "0, 1, 2", f"v = action × {number(s.max_speed)} m/s (NED)",
                         f"tracked with a {number(fleet.VELOCITY_TIME_CONSTANT)} s time "
                         "constant"])
        else:
            rows += [
                ["velocity", "0", f"surge speed (action₀ + 1)/2 × {number(s.max_speed)} m/s",
                 "set-point"],
                ["velocity", "1", f"yaw rate action₁ × {number(s.max_yaw_rate_deg)} °/s",
                 "set-point"],
                ["velocity", "2", f"heave rate action₂ × {number(s.max_heave_rate)} m/s (down)",
                 "set-point"],
            ]
        if s.model == "fossen6dof":
            from auv_formation_env.dynamics import fossen6dof
            from auv_formation_env.dynamics.vehicles import get_vehicle

            vehicle = s.vehicle.vehicles[0]
            p = fossen6dof.Fossen6DofParams.from_specs([get_vehicle(vehicle)])
            rows += [
                ["actuator", "0", f"rudder action₀ × {math.degrees(p.rudder_max[0]):.0f}°",
                 f"vehicle {vehicle}"],
                ["actuator", "1", f"stern plane action₁ × {math.degrees(p.stern_max[0]):.0f}°",
                 "positive pitches the nose down"],
                ["actuator", "2", f"shaft speed (action₂ + 1)/2 × {p.rpm_max[0]:.0f} rpm", ""],
            ]
        return [table(["level", "component", "scaling", "how the vehicle takes it"], rows,
                      [2, 2, 5, 6])]

    @staticmethod
    def _acceleration_use(model: str, lead_time: float) -> str:
        return {
            "double_integrator": "taken directly (Eq. 15)",
            "kinematic": "the hand-point acceleration of Eq. 13-14 (Eq. 11 vehicles)",
            "delayed_nonlinear": "the input u_i of Eq. 29",
            "fossen6dof": f"through the autopilots, tracking v + a × {number(lead_time)} s",
        }[model]


class RewardTable(PresetDirective):
    """``afe-rewards PRESET``: reward terms, their weights in this preset and formulas."""

    def build(self):
        weights = self.scenario.rewards
        rows = []
        for f in dataclasses.fields(weights):
            if f.name == "progress_discount":
                rows.append([code("rewards.progress_discount"),
                             number(weights.progress_discount), REWARD_FORMULAS[f.name]])
                continue
            if f.name == "extra":  # registered terms beyond the built-in ones (none in presets)
                for name, weight in weights.extra:
                    rows.append([code(f"reward_{name}"), number(weight),
                                 "a registered term (task.terms.register_term)"])
                continue
            if f.name not in REWARD_FORMULAS:
                raise ValueError(f"reward term {f.name!r} has no formula in the docs extension")
            rows.append([code(f"reward_{f.name}"), number(getattr(weights, f.name)),
                         REWARD_FORMULAS[f.name]])
        return [table(["infos key", "weight w", "term (per agent and step)"], rows, [3, 1, 8])]


class ArgumentTable(PresetDirective):
    """``afe-arguments PRESET``: every Scenario field with the preset's value and its doc; a
    section (a dataclass field) is followed by its own fields as ``section.field``."""

    def build(self):
        module = _scenario_module()
        s, default = self.scenario, module.Scenario()
        docs = field_docs(module.Scenario)
        rows = []
        for f in dataclasses.fields(module.Scenario):
            value, base = getattr(s, f.name), getattr(default, f.name)
            if dataclasses.is_dataclass(value):
                rows += self._section(f.name, value, base, docs.get(f.name, ""))
                continue
            if f.name not in docs:
                logger.warning(f"Scenario.{f.name} has no documentation",
                               location=self.get_location())
            rows.append(self._row(f.name, value, base, docs.get(f.name, "")))
        return [table(["argument", "value in this preset", "vs default", "meaning"], rows,
                      [3, 4, 1, 8])]

    @staticmethod
    def _row(name, value, base, doc) -> list:
        shown = short(value)
        shown = shown if len(shown) < 60 else shown[:57] + "..."
        return [code(name), code(shown), "" if value == base else "changed", rich(doc)]

    def _section(self, name, value, base, doc) -> list[list]:
        """The section's row (its class's summary) and one row per field of it."""
        cls = type(value)
        summary = (inspect.getdoc(cls) or doc).split("\n\n")[0]
        kind = getattr(value, "kind", None)
        label = f"{cls.__name__} (kind {kind!r})" if isinstance(kind, str) else cls.__name__
        rows = [[code(name), code(label), "" if value == base else "changed",
                 rich(" ".join(summary.split()))]]
        if type(base) is not cls:  # another registered model than the default's
            try:
                base = cls()
            except TypeError:
                base = value
        sub_docs = field_docs(cls)
        for f in dataclasses.fields(cls):
            rows.append(self._row(f"{name}.{f.name}", getattr(value, f.name),
                                  getattr(base, f.name), sub_docs.get(f.name, "")))
        return rows


class StartingState(PresetDirective):
    """``afe-start PRESET``: how ``core/episode.py`` places the vehicles at reset, with the
    preset's values."""

    def build(self):
        s = self.scenario
        depth = f" plus {number(s.initial_depth)} m of depth" if s.initial_depth else ""
        leader = (f"The leader starts uniformly in (−{number(s.leader_spread)}, "
                  f"{number(s.leader_spread)}) m per axis (NED){depth}.")
        if s.initial_layout == "uniform":
            followers = (f"The followers start uniformly in (−{number(s.follower_spread)}, "
                         f"{number(s.follower_spread)}) m per axis{depth}, independently of "
                         "their slots (the paper's §4).")
        else:
            followers = (f"Each follower starts within ±{number(s.follower_spread)} m per axis "
                         f"of its {s.formation.shape} formation slot ({number(s.formation.spacing)}"
                         " m spacing) around the leader.")
        motion = (f"Every vehicle starts at {number(s.initial_speed)} m/s along the reference "
                  f"path's heading ({number(s.reference.heading_deg)}°); the reference moves "
                  f"{s.reference.kind} at {number(s.reference.speed)} m/s.")
        seed = ("All of it, and the episode's graph, delays and losses, follows from the seed "
                "given to reset (Gymnasium's seeding).")
        text = nodes.Text(f": {leader} {followers} {motion} {seed}")
        return [nodes.paragraph("", "", nodes.literal(text=s.name), text)]


class EpisodeEnd(PresetDirective):
    """``afe-ending PRESET``: this preset's termination and truncation settings."""

    def build(self):
        s = self.scenario
        collision = ("ends the episode (termination)" if s.terminate_on_collision
                     else "is penalised and counted, and the episode goes on")
        text = (f": a follower farther than region_radius = {number(s.region_radius)} m from "
                f"the leader terminates the episode; a collision (closer than "
                f"collision_distance = {number(s.collision_distance)} m) {collision}; "
                f"truncation at duration = {number(s.duration)} s "
                f"({round(s.duration / s.dt)} steps of {number(s.dt)} s). Success: a formation "
                f"error below success_threshold = {number(s.success_threshold)} m.")
        return [nodes.paragraph("", "", nodes.literal(text=s.name), nodes.Text(text))]


class PresetTable(SphinxDirective):
    """``afe-presets``: every preset, linked to its page through ``:pages:`` lines
    ``preset: document``."""

    has_content = True

    def run(self):
        pages = dict(line.split(":", 1) for line in self.content if ":" in line)
        rows = []
        for name, s in _scenario_module().PRESETS.items():
            page = pages.get(name, "").strip()
            if page:
                ref = nodes.paragraph()
                ref += self._link(name, page)
            else:
                ref = code(name)
            rows.append([ref, f"{s.n_followers} × {s.model}", s.description])
        return [table(["preset", "followers", "what"], rows, [3, 3, 8])]

    def _link(self, name: str, page: str):
        from sphinx.addnodes import pending_xref

        xref = pending_xref("", refdomain="std", reftype="doc", reftarget=page,
                            refexplicit=True, refdoc=self.env.docname)
        xref += nodes.literal(text=name)
        return xref


class VersionTable(PresetDirective):
    """``afe-versions PRESET``: the registered versioned module(s) of a preset."""

    def build(self):
        envs = importlib.import_module("auv_formation_env.envs")
        environment = importlib.import_module("auv_formation_env.environment")
        rows = [[code(module), str(v), code(environment.env_name(self.scenario, v))]
                for module, (p, v) in envs.ENVIRONMENTS.items() if p == self.arguments[0]]
        if not rows:
            raise ValueError("no registered versioned module")
        return [table(["module", "version", "metadata name"], rows, [4, 1, 4])]


class OptionalTocTree(TocTree):
    """A toctree whose entries are listed only if their document exists (pages that other
    branches add arrive by merge)."""

    def run(self):
        here = Path(self.env.doc2path(self.env.docname)).parent
        keep = []
        for line in self.content:
            entry = line.strip()
            if not entry or entry.startswith(":"):
                continue
            target = re.sub(r"^.*<(.+)>$", r"\1", entry)
            if any((here / f"{target}{suffix}").exists() for suffix in (".md", ".rst", ".ipynb")):
                keep.append(line)
        if not keep:
            return []
        self.content = type(self.content)(keep, items=[("", i) for i in range(len(keep))])
        return super().run()


def setup(app):
    app.add_directive("afe-observation", ObservationTable)
    app.add_directive("afe-card", EnvironmentCard)
    app.add_directive("afe-actions", ActionTable)
    app.add_directive("afe-rewards", RewardTable)
    app.add_directive("afe-arguments", ArgumentTable)
    app.add_directive("afe-start", StartingState)
    app.add_directive("afe-ending", EpisodeEnd)
    app.add_directive("afe-presets", PresetTable)
    app.add_directive("afe-versions", VersionTable)
    app.add_directive("optional-toctree", OptionalTocTree)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
