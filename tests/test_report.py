"""The HTML report (bench/report.py, bench/svg.py, `bench report`): content, escaping, self-containment."""

from __future__ import annotations

import itertools
import json
import math
import re
from collections import Counter
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from bench import cli
from bench.record import RunRecord, config_hash
from bench.report import OKABE_ITO, render_report, script_json, write_report
from bench.svg import Frame, path_d, simplify
from bench.world import load_world, parse_world, world_to_dict

ROOT = Path(__file__).resolve().parents[1]
CLASSIC = sorted((ROOT / "worlds" / "classic").glob("*.json"))

# ----------------------------------------------------------------------------- synthetic records
# The planners do not run here: the report is a pure function of records, so the tests build
# records in the store's vocabulary (RunRecord.to_dict), with paths that go around the covers.

PLANNERS = {  # label -> (stochastic, kind of trace)
    "optimal": (False, "optimal"),
    "dummy_target": (False, "dummy"),
    "potential_field": (False, "plain"),
    "tangent_bug": (False, "plain"),
    "ompl_rrtstar": (True, "anytime"),
    "ompl_prm": (True, "anytime"),
    "ompl_rrtstar_dubins": (True, "anytime"),
}


def detour_path(world, rng: np.random.Generator | None, n: int = 400, wiggle: float = 0.0) -> np.ndarray:
    """start -> goal, each point pushed out of every cover it falls in (radially in the cover's
    unit-circle frame): a plausible path around obstacles, drawn as a polyline of n points."""
    s, g = np.array(world.start[:2]), np.array(world.goal)
    t = np.linspace(0, 1, n)[:, None]
    p = s + t * (g - s)
    if wiggle and rng is not None:
        normal = np.array([-(g - s)[1], (g - s)[0]]) / np.linalg.norm(g - s)
        k = rng.integers(1, 4)
        p = p + normal * (wiggle * rng.normal() * np.sin(np.pi * k * t))
    cov = world.covers
    for _ in range(3):
        for j in range(len(cov)):
            c, (a, b), ang = cov.centers[j], cov.semi_axes[j], cov.angles[j]
            cs, sn = math.cos(ang), math.sin(ang)
            d = p - c
            u = np.stack([(d[:, 0] * cs + d[:, 1] * sn) / a, (-d[:, 0] * sn + d[:, 1] * cs) / b], axis=1)
            r = np.hypot(u[:, 0], u[:, 1])
            inside = r < 1.02
            u[inside] *= (1.02 / np.maximum(r[inside], 1e-9))[:, None]
            lx, ly = u[:, 0] * a, u[:, 1] * b
            p = np.stack([c[0] + lx * cs - ly * sn, c[1] + lx * sn + ly * cs], axis=1)
    p[0] = s
    return p


def _length(p: np.ndarray) -> float:
    return float(np.sum(np.hypot(*np.diff(p[:, :2], axis=0).T)))


def make_record(world, label: str, seed: int, status: str = "success", path=None, planner: str | None = None,
                params: dict | None = None, experiment: str = "exp1", message: str = "", **extra) -> dict:
    planner = planner or label
    params = params or {"budget_scale": 1.0}
    if path is None:
        stochastic, _ = PLANNERS.get(label, (False, "plain"))
        rng = np.random.default_rng(seed) if stochastic else None
        path = detour_path(world, rng, wiggle=2.0 if stochastic else 0.0)
        if status != "success":
            path = path[: len(path) // 2]
    path = np.asarray(path, dtype=float)
    L = _length(path)
    opt = extra.pop("optimal_length", None)
    straight = world.straight_distance
    kind = PLANNERS.get(label, (False, "plain"))[1]
    trace, progress = {}, ()
    if kind == "dummy":
        idx = np.linspace(0, len(path) - 1, 6).astype(int)
        dts = path[idx[1:-1], :2]
        segs = [[*path[i, :2], 0.5 + 0.1 * k, _length(path[i:j + 1])] for k, (i, j) in enumerate(itertools.pairwise(idx))]
        tt = np.linspace(0, 10, 60)
        trace = {"dummy_targets": dts.tolist(), "segments": segs,
                 "lyapunov": np.stack([tt, 50 * np.exp(-tt / 3)], axis=1).tolist()}
        extra.setdefault("lyapunov_share", 0.97)
    elif kind == "anytime" and status == "success":
        times = np.sort(np.random.default_rng(seed).uniform(0.01, 0.9, 8))
        costs = L * (1 + np.linspace(0.3, 0.0, 8))
        progress = tuple((float(a), float(b)) for a, b in zip(times, costs))
        trace = {"exact": False}
    elif kind == "optimal":
        trace = {"optimal_length": L}
    ok = status == "success"
    rec = RunRecord(
        world=world.name, planner=planner, params=params, seed=seed, status=status, message=message,
        label=label, world_hash=world.content_hash,
        planner_config_hash=config_hash(planner, "1.0", params), planner_version="1.0", experiment=experiment,
        budget=1.0, correct=ok, path_length=L, performance_index=L / straight,
        optimality_ratio=(L / opt) if opt else None, optimal_length=opt,
        min_clearance=0.4 + 0.01 * seed if ok else None, mean_clearance=2.0 if ok else None,
        total_turning=1.5, max_curvature=0.8, smoothness=0.01,
        planning_time=0.01 * (1 + seed % 5) * (10 if "ompl" in planner else 1), cpu_time=0.009,
        navbench_version="0.1.0", host="testhost", started="2026-12-12T13:00:00Z",
        finished="2026-12-12T13:00:01Z", path=tuple(map(tuple, path.tolist())), trace=trace, progress=progress,
        **extra)
    return rec.to_dict()


def synthetic_runs(worlds, labels=tuple(PLANNERS), seeds=range(1, 4), failures: bool = True) -> list[dict]:
    """Records for every (world, label, seed); deterministic labels get one seed. Some fail."""
    out = []
    for w in worlds:
        opt = _length(detour_path(w, None))
        for lab in labels:
            stochastic = PLANNERS.get(lab, (True, "plain"))[0]
            for seed in (seeds if stochastic else [1]):
                status, msg = "success", ""
                if failures and lab == "potential_field" and w.name == "u_trap":
                    status, msg = "local_minimum", "stuck at (23.1, 20.0): |F| < 1e-3 for 2 s"
                if failures and lab == "ompl_prm" and seed == 2:
                    status, msg = "timeout", "no solution within the 1 s budget"
                out.append(make_record(w, lab, seed, status, message=msg, optimal_length=opt))
    for i, r in enumerate(out):
        r["id"] = i + 1
    return out


def world_docs(worlds) -> dict[str, dict]:
    return {w.content_hash: world_to_dict(w) for w in worlds}


# ----------------------------------------------------------------------------- an HTML reader

class Tree(HTMLParser):
    """Collects elements (tag, attrs, the text inside) and script bodies, without a DOM."""

    def __init__(self, text: str):
        super().__init__(convert_charrefs=True)
        self.elements: list[tuple[str, dict]] = []
        self.scripts: list[tuple[dict, str]] = []
        self.text: list[str] = []
        self._script: dict | None = None
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.elements.append((tag, a))
        if tag == "script":
            self._script = a
            self.scripts.append((a, ""))

    def handle_endtag(self, tag):
        if tag == "script":
            self._script = None

    def handle_data(self, data):
        if self._script is not None:
            a, body = self.scripts[-1]
            self.scripts[-1] = (a, body + data)
        else:
            self.text.append(data)

    def find(self, tag: str, **attrs) -> list[dict]:
        out = []
        for t, a in self.elements:
            if t != tag:
                continue
            if all((a.get(k.rstrip("_")) or "").split().__contains__(v) if k == "class_" else a.get(k) == v
                   for k, v in attrs.items()):
                out.append(a)
        return out


@pytest.fixture(scope="module")
def classic():
    return [load_world(p) for p in CLASSIC]


@pytest.fixture(scope="module")
def report(classic):
    runs = synthetic_runs(classic)
    return runs, render_report(runs, world_docs(classic), [], title="test report", generated="2026-12-12T14:00:00Z")


def _section(html: str, world: str) -> str:
    m = re.search(r'<section class="world" id="w\d+" data-name="' + re.escape(world.lower()) + r'">(.*?)</section>',
                  html, re.DOTALL)
    assert m, f"no section for {world}"
    return m.group(1)


# ----------------------------------------------------------------------------- tests

def test_overview_has_a_row_per_planner_with_counts(report, classic):
    _runs, html = report
    m = re.search(r'<table class="sortable" id="overview">.*?<tbody>(.*?)</tbody>', html, re.DOTALL)
    rows = re.findall(r'<tr[^>]*data-cls="(p\d+)"[^>]*>(.*?)</tr>', m.group(1), re.DOTALL)
    labels = [re.search(r'<td class="pl" data-v="([^"]*)"', r).group(1) for _, r in rows]
    assert sorted(labels) == sorted(PLANNERS) and labels[0] == "optimal"  # each once, the yardstick first
    # ranked by correctness: the two planners with failures come last, the less correct one last
    assert labels[-2:] == ["potential_field", "ompl_prm"]
    pf = dict(zip(labels, (r for _, r in rows)))["potential_field"]
    cells = re.findall(r'<td data-v="([^"]*)"', pf)
    # worlds, runs, success share, correct share, ratio, PI, time, then the outcomes in OUTCOMES order
    assert cells[0] == str(len(classic)) and cells[1] == str(len(classic))
    assert float(cells[2]) == pytest.approx((len(classic) - 1) / len(classic))
    assert float(cells[3]) == pytest.approx((len(classic) - 1) / len(classic))
    assert cells[7] == "1"  # one local minimum (u_trap)
    prm = dict(zip(labels, (r for _, r in rows)))["ompl_prm"]
    assert re.findall(r'<td data-v="([^"]*)"', prm)[9] == str(len(classic))  # a timeout on each world (seed 2)


def test_overview_marks_the_best_value_per_column(report):
    _, html = report
    table = re.search(r'id="overview">(.*?)</table>', html, re.DOTALL).group(1)
    rows = {re.search(r'data-v="([^"]*)"', r).group(1): r
                for r in re.findall(r"<tr[^>]*data-cls[^>]*>(.*?)</tr>", table, re.DOTALL)}
    correct_cells = {k: re.findall(r"<td data-v=\"[^\"]*\"( class=\"best\")?>", v)[3] for k, v in rows.items()}
    # Every planner but potential_field and ompl_prm is always correct: those are marked best,
    # the optimum (the yardstick) aside.
    assert {k for k, v in correct_cells.items() if v} == set(PLANNERS) - {"potential_field", "ompl_prm", "optimal"}
    # No star in a failure column, ever (a zero there is no merit).
    for r in rows.values():
        assert not any(re.findall(r"<td data-v=\"[^\"]*\"( class=\"best\")?>", r)[7:])
    # The optimum is the yardstick, never starred for PI or ratio.
    opt_cells = re.findall(r"<td data-v=\"[^\"]*\"( class=\"best\")?>", rows["optimal"])
    assert not opt_cells[4] and not opt_cells[5]


def test_world_sections_draw_every_run_and_the_world(report, classic):
    runs, html = report
    for w in classic:
        sec = _section(html, w.name)
        assert sec.count('<svg class="world"') == 1
        polygons = sum(o.kind == "polygon" for o in w.obstacles)
        assert sec.count('<ellipse class="cover"') == len(w.obstacles)
        assert sec.count('<ellipse class="body"') == len(w.obstacles) - polygons
        assert sec.count('<polygon class="body"') == polygons
        n = sum(1 for r in runs if r["world"] == w.name)
        assert len(re.findall(r'<g class="run p\d+">', sec)) == n
        # one bold path per planner, the rest faint
        assert len(re.findall(r'<path class="pe"', sec)) == len(PLANNERS)
        assert 'stroke-dasharray="9 6"' in sec  # the optimal path, dashed
        assert sec.count('class="dt"') == 4  # the dummy-target run's four dummy targets


def test_world_table_median_and_quartiles_over_seeds(report, classic):
    runs, html = report
    w = classic[0]
    sec = _section(html, w.name)
    row = re.search(r'<tr data-cls="p\d+"><td class="pl" data-v="ompl_rrtstar">.*?</tr>', sec, re.DOTALL).group(0)
    lengths = [r["path_length"] for r in runs if r["world"] == w.name and r["label"] == "ompl_rrtstar"]
    cells = re.findall(r'<td data-v="([^"]*)"[^>]*>(.*?)</td>', row, re.DOTALL)
    assert cells[2][1].startswith(f"{len(lengths)}/{len(lengths)}")  # correct
    assert cells[3][1] == "none"  # failures
    med = float(cells[4][0])
    assert med == pytest.approx(float(np.median(lengths)))
    q1, q3 = np.percentile(lengths, [25, 75])
    assert f"{q1:.3f} – {q3:.3f}" in cells[4][1]


def test_failures_listed_with_kind_and_message(report):
    _, html = report
    sec = _section(html, "u_trap")
    assert "local minimum</b> × 1" in sec
    assert "stuck at (23.1, 20.0): |F| &lt; 1e-3 for 2 s" in sec
    assert "timeout</b> × 1" in sec and "no solution within the 1 s budget" in sec


def test_strip_plots_and_anytime_curves_for_stochastic_planners(report):
    _, html = report
    sec = _section(html, "empty")
    plots = re.findall(r'<svg class="plot ?"[^>]*aria-label="([^"]*)"', sec)
    assert "path length (successful runs)" in plots
    assert "planning time, s (all runs)" in plots
    assert "best path cost over time, s" in plots
    assert "V(t) over t (simulated time)" in plots
    # three stochastic planners in the strip plots, with one dot per run (PRM: 2 successes of 3)
    strip = re.search(r'aria-label="path length \(successful runs\)">(.*?)</svg>', sec, re.DOTALL).group(1)
    dots = "".join(re.findall(r'<path class="dots" stroke="[^"]+" d="([^"]+)"', strip))
    assert dots.count("h0") == 3 + 2 + 3


def test_colours_are_okabe_ito_and_stable_per_planner(report):
    _, html = report
    pal = {v.lower() for v in OKABE_ITO.values()}
    data = json.loads(Tree(html).scripts[0][1])
    colours = {c["label"]: c["colour"].lower() for c in data["configs"]}
    assert set(colours.values()) <= pal
    assert len(set(colours.values())) == len(colours)
    for c in data["configs"]:
        # every drawn path of that planner carries the same colour
        found = set(re.findall(r'<g class="run ' + c["cls"] + r'"><path class="p[ef]a?" stroke="([^"]+)"', html))
        assert {x.lower() for x in found} == {colours[c["label"]]}


def test_planner_colours_survive_a_subset(classic):
    a = render_report(synthetic_runs(classic[:1]), world_docs(classic[:1]))
    b = render_report(synthetic_runs(classic[:1], labels=("tangent_bug", "ompl_prm")), world_docs(classic[:1]))

    def cols(h):
        return {c["label"]: c["colour"] for c in json.loads(Tree(h).scripts[0][1])["configs"]}
    assert cols(b)["tangent_bug"] == cols(a)["tangent_bug"] and cols(b)["ompl_prm"] == cols(a)["ompl_prm"]


def test_self_contained_no_network_reference(report):
    _, html = report
    t = Tree(html)
    assert not t.find("link") and not t.find("img") and not t.find("iframe")
    for tag, a in t.elements:
        for k in ("src", "href", "xlink:href", "action", "data"):
            v = a.get(k)
            assert v is None or v.startswith("#"), (tag, k, v)
        assert "url(" not in (a.get("style") or "")
    assert not re.search(r"https?://|//[a-z0-9.-]+\.[a-z]{2,}/", re.sub(r"<svg[^>]*>", "", html).replace(
        'http-equiv="Content-Security-Policy"', ""))
    assert "@import" not in html and "url(" not in html
    assert all("src" not in a for a, _ in t.scripts)


HOSTILE = ["<script>alert(1)</script>", "<img src=x onerror=alert(1)>"]


def hostile_inputs(classic):
    """Two worlds named with markup, a planner label, parameters and messages with markup."""
    base = world_to_dict(classic[0])
    worlds, runs = [], []
    for i, name in enumerate(HOSTILE):
        doc = dict(base, name=name, description=f'desc {name} "quoted" & </section>',
                   reference={"path_length": 40.0, "note": name})
        w = parse_world(doc, source=f"hostile{i}")
        worlds.append(w)
        for lab in ("dummy_target", name, "ompl_rrtstar"):
            for seed in (1, 2):
                r = make_record(w, lab, seed, planner="ompl_rrtstar" if lab == name else lab,
                                params={"p": "\"><svg onload=alert(2)>", "</script>": 1},
                                status="error" if seed == 2 else "success",
                                message=f"failed: {HOSTILE[1 - i]} </script><script>alert(3)</script>")
                runs.append(r)
    exps = [{"id": "exp1", "name": HOSTILE[0], "command": f"bench run {HOSTILE[1]}", "host": "<b>h</b>",
             "spec": {"x": "</script><script>alert(4)</script>"}}]
    return worlds, runs, exps


def test_every_string_from_worlds_and_planners_is_escaped(classic):
    worlds, runs, exps = hostile_inputs(classic)
    html = render_report(runs, {w.content_hash: world_to_dict(w) for w in worlds}, exps, title=HOSTILE[1])
    for bad in HOSTILE + ["<svg onload", "<b>h</b>", "alert(3)</script>"]:
        assert bad not in html, bad
    # they show as text
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in html and "&lt;img src=x onerror=alert(1)&gt;" in html
    t = Tree(html)
    assert [a for a, _ in t.scripts] == [{"type": "application/json", "id": "nb-data"}, {}]
    assert not t.find("img") and not [a for tg, a in t.elements if any(k.startswith("on") for k in a)]
    # exactly the elements this module writes: no tag from the inputs got through
    assert {tag for tag, _ in t.elements} <= {
        "html", "head", "meta", "title", "style", "body", "header", "h1", "h2", "h3", "h4", "div", "span",
        "label", "input", "svg", "line", "nav", "ul", "li", "a", "main", "section", "p", "table", "thead",
        "tbody", "tfoot", "tr", "th", "td", "small", "br", "figure", "figcaption", "button", "rect", "ellipse",
        "circle", "g", "path", "polygon", "text", "details", "summary", "b", "i", "code", "pre", "footer",
        "script", "time"}
    data = json.loads(t.scripts[0][1])
    assert HOSTILE[0] in data["title"] or HOSTILE[1] == data["title"]
    assert any(c["label"] == HOSTILE[0] for c in data["configs"])


def test_script_json_cannot_close_the_script():
    s = script_json({"a": "</script><!-- & \u2028"})
    assert "<" not in s and ">" not in s and "&" not in s and "\u2028" not in s
    assert json.loads(s) == {"a": "</script><!-- & \u2028"}


def test_simplify_keeps_shape_within_tolerance():
    t = np.linspace(0, 2 * np.pi, 20_000)
    pts = np.stack([500 + 400 * np.cos(t), 300 + 200 * np.sin(3 * t)], axis=1)
    keep = simplify(pts, 0.6)
    assert keep[0] == 0 and keep[-1] == len(pts) - 1 and len(keep) < 800
    kept = pts[keep]
    # every dropped point lies within the tolerance of the kept polyline
    from shapely import LineString, Point
    line = LineString(kept)
    sample = pts[::97]
    assert max(line.distance(Point(p)) for p in sample) <= 0.6 + 1e-9


def test_path_data_round_trips_on_a_tenth_grid():
    scr = np.array([[10.04, 20.0], [15.0, 20.0], [15.0, 30.26]])
    d = path_d(scr, tol=0.0)
    assert d == "M10 20l5 0 0 10.3"


def test_drawing_downsamples_but_metrics_use_the_record(classic):
    w = classic[0]
    dense = detour_path(w, None, n=50_000)
    r = make_record(w, "tangent_bug", 1, path=dense)
    r["path_length"] = 123.456789  # the harness's figure: the report shows it, never recomputes
    html = render_report([r], world_docs([w]))
    d = re.search(r'<path class="pe" stroke="[^"]+" d="([^"]+)"', html).group(1)
    assert d.count(" ") // 2 < 400 < len(dense)
    assert "123.457" in html
    fr = Frame(*w.bounds)
    end = fr.xy(dense[-1:])[0]
    # the last drawn vertex is the path's last point (to the 0.1 grid)
    nums = [float(x) for x in re.findall(r"-?\d+(?:\.\d+)?", d)]
    x, y = nums[0], nums[1]
    for i in range(2, len(nums), 2):
        x, y = x + nums[i], y + nums[i + 1]
    assert abs(x - end[0]) < 0.2 and abs(y - end[1]) < 0.2


def test_paper_side_by_side_for_worlds_with_reference(classic):
    w = load_world(ROOT / "worlds" / "model1.json")  # Table I and Table VI in its reference
    ref = w.reference
    runs = [make_record(w, lab, 1) for lab in ("optimal", "dummy_target", "tangent_bug")]
    html = render_report(runs, world_docs([w]))
    sec = _section(html, w.name)
    paper = re.search(r'<div class="paper">(.*)</div>', sec, re.DOTALL).group(1)
    table6 = re.search(r'<tr class="paperrow">(.*?)</tr>', paper, re.DOTALL).group(1)
    assert "the paper (Table VI)" in table6 and f"{ref['path_length']:.4f}" in table6
    assert f"{ref['performance_index']:.2f}" in table6 and f"{ref['time_s']:.3g} s" in table6
    for lab in ("optimal", "dummy_target", "tangent_bug"):
        assert f'data-v="{lab}"' in paper
    dt = next(r for r in runs if r["label"] == "dummy_target")
    d = dt["path_length"] - ref["path_length"]
    assert f"{d:+.4f}" in paper
    assert "k1=68.5" in paper  # the paper's gains, from the world's preset
    seg = re.search(r'<table class="sortable seg">.*?<tbody>(.*?)</tbody>', paper, re.DOTALL).group(1)
    rows = re.findall(r"<tr>(.*?)</tr>", seg, re.DOTALL)
    assert len(rows) == max(len(dt["trace"]["segments"]), len(ref["segments"]))
    cells = [re.findall(r"<td[^>]*>(.*?)</td>", r) for r in rows]
    # the paper's columns: initial conditions, dummy target (the start point first), segment length
    assert cells[0][4] == "[2.0000, 8.0000, 1.5708]" and cells[0][5] == "(start point)" and cells[0][6] == "2.8528"
    assert cells[1][5] == "[7.18, 11.42]" and cells[1][6] == "0.0023"
    assert cells[7][5] == "[31.00, 24.80]" and cells[8][5] == "—"
    assert cells[9][4] == "—" and cells[9][6] == "14.4907"
    # no paper block where the world has no reference
    plain = [make_record(classic[0], "dummy_target", 1)]
    assert '<div class="paper">' not in _section(render_report(plain, world_docs(classic[:1])), classic[0].name)


def test_metadata_footer(report):
    _, html = report
    foot = re.search(r'<footer id="meta">(.*)</footer>', html, re.DOTALL).group(1)
    assert "navbench that ran the planners</th><td>0.1.0" in foot
    assert "testhost" in foot and "2026-12-12T14:00:00Z" in foot
    assert "budget_scale=1.0" in foot and "1-3" in foot  # parameters and seed ranges


def test_configurations_of_one_label_are_told_apart(classic):
    w = classic[0]
    runs = [make_record(w, "dummy_target", 1, params={"k1": 68.5, "k2": 0.49}),
            make_record(w, "dummy_target", 1, params={"k1": 90.0, "k2": 0.49})]
    html = render_report(runs, world_docs([w]))
    assert 'data-v="dummy_target[k1=68.5]"' in html and 'data-v="dummy_target[k1=90.0]"' in html


def test_reruns_across_experiments_are_not_counted_twice(classic):
    w = classic[0]
    a = make_record(w, "tangent_bug", 1, experiment="e1")
    b = make_record(w, "tangent_bug", 1, experiment="e2", status="collision", message="newer")
    a["id"], b["id"] = 1, 2
    html = render_report([a, b], world_docs([w]))
    row = re.search(r'id="overview">.*?<tbody>(.*?)</tbody>', html, re.DOTALL).group(1)
    assert re.findall(r'<td data-v="([^"]*)"', row)[1] == "1"  # one run
    assert "newer" in html


# ----------------------------------------------------------------------------- the database and the CLI

def _db(tmp_path, classic, runs=None):
    from bench.store import Store

    runs = runs if runs is not None else synthetic_runs(classic[:2], labels=("optimal", "tangent_bug", "ompl_prm"))
    db = tmp_path / "r.sqlite"
    with Store(db) as st:
        st.add_experiment({"id": "exp1", "name": "unit", "created": "2026-12-12T13:00:00Z",
                           "command": "bench run experiments/unit.toml", "navbench_version": "0.1.0",
                           "host": "testhost", "spec": {"seeds": [1, 2, 3]}})
        for w in classic[:2]:
            st.add_world(w.content_hash, w.name, w.source, world_to_dict(w))
        for r in runs:
            st.add_config(r["planner_config_hash"], r["planner"], r["planner_version"], r["params"])
            st.add_run(RunRecord.from_dict(r))
    return db, runs


def test_write_report_from_a_database(tmp_path, classic):
    db, _runs = _db(tmp_path, classic)
    out = write_report(db, tmp_path / "out" / "r.html")
    html = out.read_text()
    assert html.count('<section class="world"') == 2
    assert "bench run experiments/unit.toml" in html and "unit" in html
    # the report command as typed, its absolute paths shortened: they are outside the current directory
    assert "bench report --db .../r.sqlite -o .../r.html" in html and str(tmp_path) not in html
    sub = write_report(db, tmp_path / "s.html", worlds=[classic[0].name], planners=["ompl_*"]).read_text()
    assert sub.count('<section class="world"') == 1
    assert 'data-v="ompl_prm"' in sub and 'data-v="tangent_bug"' not in sub


def test_cli_report(tmp_path, classic, capsys):
    db, _ = _db(tmp_path, classic)
    out = tmp_path / "cli.html"
    assert cli.main(["report", str(db), "-o", str(out), "--experiment", "exp1"]) == 0
    assert out.exists() and "wrote" in capsys.readouterr().out
    assert cli.main(["report", str(tmp_path / "missing.sqlite")]) == 2
    err = capsys.readouterr().err.strip()
    assert "missing.sqlite" in err and "\n" not in err
    assert cli.main(["report", str(db), "--experiment", "nope"]) == 2
    err = capsys.readouterr().err.strip()
    assert "nope" in err and "exp1" in err and "Traceback" not in err
    assert cli.main(["report", str(db), "--worlds", "no_such_world", "-o", str(out)]) == 2
    assert "no runs match" in capsys.readouterr().err


def test_a_world_that_cannot_be_drawn_is_said_so(classic):
    w = classic[0]
    r = make_record(w, "tangent_bug", 1)
    html = render_report([r], {})  # document missing from the store
    assert "Cannot draw this world" in html and "not in the database" in html
    assert Counter(re.findall(r"<section", html))["<section"] == 2  # overview + the world


def test_runs_stopped_by_the_clock_are_marked(classic):
    w = classic[0]
    a = make_record(w, "ompl_prm", 1)
    b = make_record(w, "ompl_prm", 2)
    a["trace"] = {"reproducible": False, "stopped_by": "time"}
    b["trace"] = {"reproducible": True}
    sec = _section(render_report([a, b], world_docs([w])), w.name)
    assert 'title="1 of 2 runs was stopped by the clock' in sec
    c = make_record(w, "ompl_rrtstar", 1)
    c["trace"] = {"reproducible": True}
    assert "stopped by the clock:" not in _section(render_report([c], world_docs([w])), w.name).split("</table>")[0]


# ----------------------------------------------------------------------------- the committed reference report
# reports/paper.html is made by (the README's command):
#   bench run experiments/paper.toml --db results/paper.sqlite
#   bench report results/paper.sqlite -o reports/paper.html

PAPER_HTML = ROOT / "reports" / "paper.html"
PAPER_TOML = ROOT / "experiments" / "paper.toml"
VOLATILE = re.compile(r"<!--v-->.*?<!--/v-->", re.DOTALL)


def normalise(html: str) -> str:
    """Mask what differs between two identical runs: times, dates, the host, the experiment id."""
    return VOLATILE.sub("<!--v-->~<!--/v-->", html)


def digest(html: str, numbers: bool = True) -> dict:
    """The report's content as data: title, overview rows, and per world its hash, the planner
    rows of its table (label, runs, success, failures, and the non-volatile numbers of rows
    whose runs reproduce from their seeds), its figures and the paper's rows."""
    html = normalise(html)
    out = {"title": re.search(r"<title>(.*?)</title>", html).group(1), "worlds": []}
    ov = re.search(r'id="overview">.*?<tbody>(.*?)</tbody>', html, re.DOTALL).group(1)
    out["overview"] = re.findall(r'<td class="pl" data-v="([^"]*)"', ov)
    for m in re.finditer(r'<section class="world" id="w\d+" data-name="[^"]*">(.*?)</section>', html, re.DOTALL):
        sec = m.group(1)
        w = {"name": re.search(r"<h2>(.*?) <small>", sec).group(1),
             "hash": re.search(r"world hash ([0-9a-f]+|name:[^<]*)", sec).group(1),
             "figures": sorted(re.findall(r'<svg class="(?:plot ?|world)"[^>]*aria-label="([^"]*)"', sec)),
             "rows": []}
        table = re.search(r'<div class="tw"><table class="sortable"><thead>(.*?)</thead><tbody>(.*?)</tbody>', sec, re.DOTALL)
        w["columns"] = re.findall(r"<th[^>]*>(.*?)</th>", table.group(1))
        for row in re.findall(r"<tr data-cls=\"p\d+\">(.*?)</tr>", table.group(2), re.DOTALL):
            label = re.search(r'data-v="([^"]*)"', row).group(1)
            cells = re.findall(r'<td data-v="([^"]*)"(?: class="l")?>', row)
            entry = {"label": label, "runs": cells[0], "success": cells[1], "failures": cells[2],
                     "clock": 'class="clock"' in row}
            if numbers:
                entry["values"] = re.findall(r'<td data-v="([^"]*)"', VOLATILE.sub("", row))[3:]
            w["rows"].append(entry)
        paper = re.search(r'<div class="paper">(.*?)</div>', sec, re.DOTALL)
        if paper:
            w["paper"] = re.findall(r'<tr class="paperrow">(.*?)</tr>', paper.group(1), re.DOTALL)
            w["paper_planners"] = re.findall(r'<tr data-cls="p\d+"><td class="pl" data-v="([^"]*)"', paper.group(1))
        out["worlds"].append(w)
    return out


# Planners whose paths were seen to differ between two machines with the same code and libraries
# (floating point, not the clock): TangentBug's on model1-4, 209 points on one machine, 199 on
# another (tests/test_tangent_bug.py keeps both). Their rows keep runs, successes and failures in
# the comparison; their numbers are dropped, like those of clock-stopped runs.
MACHINE_DEPENDENT = {"tangent_bug"}


def comparable(a: dict, b: dict) -> tuple[dict, dict]:
    """Two digests with the numbers dropped from rows that either report marks as stopped by
    the clock (their results depend on the machine's speed, like a time), and from the rows of
    MACHINE_DEPENDENT planners."""
    import copy

    a, b = copy.deepcopy(a), copy.deepcopy(b)
    # The ranking of clock-stopped planners depends on the machine too: compare rows by label.
    for d in (a, b):
        d["overview"] = sorted(d["overview"])
        for w in d["worlds"]:
            w["rows"] = sorted(w["rows"], key=lambda r: r["label"])
    for wa, wb in zip(a["worlds"], b["worlds"]):
        for ra, rb in zip(wa["rows"], wb["rows"]):
            if ra.get("clock") or rb.get("clock") or ra["label"] in MACHINE_DEPENDENT:
                for r in (ra, rb):
                    r.pop("values", None)
                    r.pop("clock", None)
    return a, b


def test_digest_reads_what_the_report_shows(report, classic):
    runs, html = report
    d = digest(html)
    assert sorted(d["overview"]) == sorted(PLANNERS) and d["overview"][0] == "optimal"  # ranked
    assert [w["name"] for w in d["worlds"]] == sorted(w.name for w in classic)
    empty = next(w for w in d["worlds"] if w["name"] == "empty")
    assert sorted(r["label"] for r in empty["rows"]) == sorted(PLANNERS)
    assert empty["hash"] == next(w.content_hash for w in classic if w.name == "empty")
    assert "path length (successful runs)" in empty["figures"]
    # a changed number shows in the digest; a changed time does not
    runs2 = [dict(r) for r in runs]
    for r in runs2:
        r["planning_time"] = (r["planning_time"] or 0) * 2
    same = render_report(runs2, world_docs(classic), [], title="test report", generated="another date")
    assert digest(same) == d
    runs2[0] = dict(runs2[0], path_length=runs2[0]["path_length"] + 1)
    changed = digest(render_report(runs2, world_docs(classic), [], title="test report"))
    assert changed != d
    # ... unless that planner's runs were stopped by the clock
    for r in runs2:
        if r["label"] == runs2[0]["label"] and r["world"] == runs2[0]["world"]:
            r["trace"] = dict(r["trace"], reproducible=False)
    clocked = digest(render_report(runs2, world_docs(classic), [], title="test report"))
    x, y = comparable(clocked, d)
    assert x == y


def test_our_dummy_targets_go_with_the_segment_they_ended():
    from bench.report import _reached_rows

    segs = [[0, 0, 0.1, 1.0], [1, 0, 0.2, 1.0], [2, 0, 0.3, 1.0]]
    rows = _reached_rows(segs, [[1.05, 0.0], [3.0, 0.0]], [[0, 0], [3, 0]])
    assert [r[1] for r in rows] == ["[1.05, 0.00]", "—", "[3.00, 0.00]"]
    assert [r[2] for r in rows] == [1.0, 1.0, 1.0] and rows[1][0] == [1, 0, 0.2]


def test_lyapunov_share_read_from_the_trace_when_the_record_has_none(classic):
    w = classic[0]
    r = make_record(w, "dummy_target", 1)
    r["lyapunov_share"] = None
    r["trace"]["lyapunov"] = {"t": [0, 1, 2], "V": [3, 2, 1], "share_decreasing": 0.5}
    html = render_report([r], world_docs([w]))
    assert "V decreasing over 50.0% of the simulated time" in html


def _paper_experiment():
    from bench.experiment import load_experiment
    from bench.registry import Registry

    exp = load_experiment(PAPER_TOML)
    reg = Registry(entry_points=False)
    worlds = [load_world(w) for w in exp.worlds]
    seeds = {e.label or e.name: exp.seeds_for(e, reg.get(e.name).stochastic) for e in exp.planners}
    return exp, worlds, seeds


def test_committed_paper_report_matches_the_experiment_and_the_worlds():
    """Fast: the committed report is of today's model worlds (same content hashes) and of
    experiments/paper.toml's planners and seeds, shows the paper's own figures from the worlds'
    references, is self-contained and small, and has the structure the renderer gives today."""
    html = PAPER_HTML.read_text(encoding="utf-8")
    exp, worlds, seeds = _paper_experiment()
    d = digest(html)
    assert [w["name"] for w in d["worlds"]] == sorted((w.name for w in worlds), key=str)
    by_name = {w.name: w for w in worlds}
    for w in d["worlds"]:
        world = by_name[w["name"]]
        assert w["hash"] == world.content_hash, f"{w['name']} changed since reports/paper.html was made"
        assert sorted(r["label"] for r in w["rows"]) == sorted(d["overview"])  # each ranked on its own
        for r in w["rows"]:
            assert int(r["runs"]) == len(seeds[r["label"]]), r
        ref = world.reference
        assert "paper" in w, f"{w['name']}: no side-by-side with the paper"
        row = w["paper"][0]
        assert f"{ref['path_length']:.4f}" in row and f"{ref['performance_index']:.2f}" in row
        assert sorted(w["paper_planners"]) == sorted(d["overview"])
    assert sorted(d["overview"]) == sorted(seeds)
    # the structure today's renderer gives for the same worlds, planners and seeds
    runs = []
    for w in worlds:
        for lab, ss in seeds.items():
            planner = next(e.name for e in exp.planners if (e.label or e.name) == lab)
            runs += [make_record(w, lab, s, planner=planner, experiment="x",
                                 optimal_length=_length(detour_path(w, None))) for s in ss]
    fresh = digest(render_report(runs, world_docs(worlds), [], title=d["title"]), numbers=False)
    committed = digest(html, numbers=False)
    for a, b in zip(fresh["worlds"], committed["worlds"], strict=True):
        assert a["columns"] == b["columns"] and sorted(r["label"] for r in a["rows"]) == \
            sorted(r["label"] for r in b["rows"])
        assert ("paper" in a) == ("paper" in b)
        assert f"world {a['name']} with every planner&#x27;s paths" in b["figures"]
    assert sorted(fresh["overview"]) == sorted(committed["overview"])  # the order is the data's ranking
    assert len(html.encode()) < 10 * 2**20
    assert not re.search(r'(?:src|href)="(?!#)', html)


@pytest.mark.slow
def test_committed_paper_report_is_what_the_command_produces(tmp_path):
    """Slow (minutes): rerun experiments/paper.toml and `bench report`; the result equals the
    committed report apart from times, dates and the host, and apart from the numbers of
    planners whose runs were stopped by the clock (marked †), which depend on the machine."""
    import subprocess
    import sys

    db, out = tmp_path / "paper.sqlite", tmp_path / "paper.html"
    bench = [sys.executable, "-m", "bench"]
    subprocess.run([*bench, "run", str(PAPER_TOML), "--db", str(db)], check=True, cwd=ROOT,
                   stdout=subprocess.DEVNULL)
    subprocess.run([*bench, "run", str(ROOT / "experiments" / "ablation.toml"), "--db", str(db)], check=True,
                   cwd=ROOT, stdout=subprocess.DEVNULL)
    subprocess.run([sys.executable, str(ROOT / "tools" / "paper_worlds.py"), "--ensemble", "20", "--layouts-from",
                    str(ROOT / "docs" / "data" / "ensemble.json")], check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
    subprocess.run([*bench, "run", str(ROOT / "experiments" / "ensemble.toml"), "--db", str(db)], check=True,
                   cwd=ROOT, stdout=subprocess.DEVNULL)
    subprocess.run([*bench, "report", str(db), "-o", str(out)], check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
    fresh, committed = comparable(digest(out.read_text(encoding="utf-8")),
                                  digest(PAPER_HTML.read_text(encoding="utf-8")))
    assert differences(fresh, committed) == []


# Numbers of deterministic runs agree to this, relative, across machines: the same code and
# libraries round a few last bits differently on another CPU (numpy's SIMD paths: AVX-512 or
# not), and an ill-conditioned metric amplifies that, as the maximum curvature of a path whose
# vertices come close to a straight line does (model3's dummy_target: 232271.998258 on one
# 2-core AMD EPYC, 232271.998255 on another, 1.3e-11 apart, its length equal to 12 digits).
NUMBER_RTOL = 1e-9


def differences(a, b, where: str = "") -> list[str]:
    """Where two digests differ: equal strings, equal structure, and numbers (the report's
    data-v values) within NUMBER_RTOL of each other."""
    if isinstance(a, dict) and isinstance(b, dict):
        if a.keys() != b.keys():
            return [f"{where}: keys {sorted(a)} != {sorted(b)}"]
        return [d for k in a for d in differences(a[k], b[k], f"{where}.{k}")]
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{where}: {len(a)} items != {len(b)}"]
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in differences(x, y, f"{where}[{i}]")]
    if a == b:
        return []
    try:
        x, y = float(a), float(b)
    except (TypeError, ValueError):
        return [f"{where}: {a!r} != {b!r}"]
    return [] if math.isclose(x, y, rel_tol=NUMBER_RTOL, abs_tol=0.0) else [f"{where}: {a!r} != {b!r}"]


def test_differences_takes_numbers_to_their_last_bits_and_nothing_else():
    d = {"title": "t", "worlds": [{"rows": [{"label": "p", "values": ["", "232271.998258", "52.1"]}]}]}
    same = {"title": "t", "worlds": [{"rows": [{"label": "p", "values": ["", "232271.998255", "52.1"]}]}]}
    assert differences(d, same) == []
    off = {"title": "t", "worlds": [{"rows": [{"label": "p", "values": ["", "232271.9985", "52.1"]}]}]}
    assert differences(d, off) == [".worlds[0].rows[0].values[1]: '232271.998258' != '232271.9985'"]
    assert differences(d, {**d, "title": "u"}) == [".title: 't' != 'u'"]
    assert differences({"v": ["0", "1e-300"]}, {"v": ["0", "0"]}) != []  # no absolute slack
    assert differences({"v": ["1.5"]}, {"v": ["1.5", "2"]}) != []
    assert differences({"v": "nan"}, {"v": "nan"}) == [] and differences({"v": "x"}, {"v": "y"}) != []


# ----------------------------------------------------------------------------- ranking by correctness

def _overview_rows(html: str) -> dict[str, list[tuple[str, bool]]]:
    """planner -> [(data-v, starred)] of its overview cells after the planner cell."""
    table = re.search(r'id="overview">(.*?)</table>', html, re.DOTALL).group(1)
    out = {}
    for r in re.findall(r"<tr[^>]*data-cls[^>]*>(.*?)</tr>", table, re.DOTALL):
        name = re.search(r'<td class="pl" data-v="([^"]*)"', r).group(1)
        cells = re.findall(r'<td data-v="([^"]*)"(?: class="([^"]*)")?>', r)
        out[name] = [(v, "best" in c.split()) for v, c in cells]
    return out


def _ranking_db(tmp_path, classic):
    """A constructed database: an unreachable world (enclosed_goal) where optimal proves
    no_solution, tangent_bug proves it too, RRT* finds nothing and the potential field is stuck;
    and a reachable world where one planner has the best ratio but succeeds on 1 of 3 seeds."""
    enclosed = next(w for w in classic if w.name == "enclosed_goal")
    reach = next(w for w in classic if w.name == "u_trap")
    opt = _length(detour_path(reach, None))
    start = [list(enclosed.start[:2])]
    runs = [
        make_record(enclosed, "optimal", 1, "no_solution", path=start, proved=True, expected="no_solution"),
        make_record(enclosed, "tangent_bug", 1, "no_solution", path=start, proved=True, expected="no_solution"),
        make_record(enclosed, "potential_field", 1, "local_minimum", expected="no_solution"),
    ]
    for seed in (1, 2, 3):
        runs.append(make_record(enclosed, "ompl_rrtstar", seed, "no_solution", expected="no_solution"))
    runs.append(make_record(reach, "optimal", 1, optimal_length=opt))
    runs.append(make_record(reach, "tangent_bug", 1, optimal_length=opt,
                            path=detour_path(reach, np.random.default_rng(5), wiggle=3.0)))
    runs.append(make_record(reach, "potential_field", 1, optimal_length=opt,
                            path=detour_path(reach, np.random.default_rng(6), wiggle=1.0)))
    for seed in (1, 2, 3):  # the shortest paths, but only one success in three
        ok = seed == 1
        runs.append(make_record(reach, "ompl_rrtstar", seed, "success" if ok else "timeout", optimal_length=opt,
                                path=detour_path(reach, None) * 1.0 if ok else None))
    for r in runs:  # the judge's rule (bench.metrics.is_correct)
        r["correct"] = (r["status"] == "no_solution" and r["proved"]) if r["expected"] == "no_solution" \
            else r["status"] == "success"
    for i, r in enumerate(runs):
        r["id"] = i + 1
    db, _ = _db(tmp_path, [enclosed, reach], runs)
    return db, runs, enclosed, reach


def test_stars_follow_correctness_then_quality_among_comparable_planners(tmp_path, classic):
    db, _runs, enclosed, _reach = _ranking_db(tmp_path, classic)
    html = write_report(db, tmp_path / "r.html").read_text()
    rows = _overview_rows(html)
    # correct shares: tangent_bug 2/2, potential_field 1/2, ompl_rrtstar 1/6
    assert list(rows) == ["optimal", "tangent_bug", "potential_field", "ompl_rrtstar"]
    correct = {k: (float(v[3][0]), v[3][1]) for k, v in rows.items()}
    assert correct["tangent_bug"] == (1.0, True) and not correct["potential_field"][1]
    assert not correct["ompl_rrtstar"][1] and not correct["optimal"][1]
    # ompl_rrtstar has the best ratio but a low correct share: no star for path quality; the
    # star goes to tangent_bug, the only planner within 5 points of the best correct share
    ratio = {k: v[4] for k, v in rows.items()}
    assert float(ratio["ompl_rrtstar"][0]) < float(ratio["tangent_bug"][0])
    assert ratio["tangent_bug"][1] is False  # alone in its band: nothing to compare, no star
    assert not any(starred for v in rows.values() for _, starred in v[7:])  # no failure column starred
    # proved unreachable and found nothing apart
    heads = re.findall(r"<th[^>]*>([^<]*)</th>", re.search(r'id="overview">(.*?)</thead>', html, re.DOTALL).group(1))
    i_proved, i_nothing = heads.index("proved unreachable") - 1, heads.index("found nothing") - 1
    assert rows["optimal"][i_proved][0] == "1" and rows["tangent_bug"][i_proved][0] == "1"
    assert rows["ompl_rrtstar"][i_nothing][0] == "3" and rows["ompl_rrtstar"][i_proved][0] == "0"
    # the unreachable world's table stars the proofs, not the planners with zeros
    sec = _section(html, enclosed.name)
    table = re.search(r"<tbody>(.*?)</tbody>", sec, re.DOTALL).group(1)
    order = re.findall(r'<td class="pl" data-v="([^"]*)"', table)
    assert order == ["optimal", "tangent_bug", "potential_field", "ompl_rrtstar"] or \
           order == ["optimal", "tangent_bug", "ompl_rrtstar", "potential_field"]
    starred = [re.search(r'data-v="([^"]*)"', r).group(1) for r in re.findall(r"<tr[^>]*>(.*?)</tr>", table, re.DOTALL)
               if "★" in r]
    assert starred == ["tangent_bug"]
    assert "proved unreachable 1" in table and "found nothing 3" in table


def test_quality_stars_go_to_the_band_of_comparable_correctness(classic):
    reach = next(w for w in classic if w.name == "u_trap")
    opt = _length(detour_path(reach, None))
    runs = []
    for lab, wiggle, fail_seeds in (("ompl_rrtstar", 0.0, {2, 3}), ("ompl_prm", 2.0, set()),
                                    ("ompl_rrtstar_dubins", 4.0, set())):
        for seed in (1, 2, 3):
            st = "timeout" if seed in fail_seeds else "success"
            path = detour_path(reach, np.random.default_rng(seed), wiggle=wiggle) if st == "success" else None
            runs.append(make_record(reach, lab, seed, st, path=path, optimal_length=opt))
    html = render_report(runs, world_docs([reach]), [], title="t", generated="2026-12-12T14:00:00Z")
    rows = _overview_rows(html)
    assert list(rows) == ["ompl_prm", "ompl_rrtstar_dubins", "ompl_rrtstar"]  # band by ratio, then the rest
    assert rows["ompl_prm"][4][1] and not rows["ompl_rrtstar"][4][1]  # the 33% planner's better ratio: no star
    assert rows["ompl_prm"][3][1] and rows["ompl_rrtstar_dubins"][3][1]  # both 100% correct
    assert "within 5 percentage points" in html


def test_terminal_table_ranks_by_correctness(tmp_path, classic):
    from bench.table import tables

    _, runs, enclosed, _ = _ranking_db(tmp_path, classic)
    text = tables([r for r in runs if r["world"] == enclosed.name])
    lines = [ln.split()[0] for ln in text.splitlines()[3:]]
    assert lines[:2] == ["optimal", "tangent_bug"]
    assert "found nothing 3" in text and "proved unreachable" not in text.split("tangent_bug")[1].split("\n")[0]


def test_ablation_runs_get_their_own_table_not_a_rank_or_a_world_section():
    """Runs labelled "ablation: ..." (experiments/ablation.toml stored beside the paper
    experiment) appear in the ablation table only: not in the overview, not as worlds."""
    model, extra = load_world(ROOT / "worlds/model1.json"), load_world(ROOT / "worlds/classic/u_trap.json")
    runs = [make_record(model, "dummy_target", 1, optimal_length=48.495),
            make_record(model, "ablation: escape off", 1, planner="dummy_target", status="local_minimum"),
            make_record(extra, "ablation: default", 1, planner="dummy_target")]
    d = digest(render_report(runs, world_docs([model, extra]), [], title="t"))
    assert [w["name"] for w in d["worlds"]] == ["model1"]
    assert d["overview"] == ["dummy_target"]
    html = render_report(runs, world_docs([model, extra]), [], title="t")
    assert 'id="ablation-sec"' in html and "escape off" in html and "u_trap" in html


def test_ensemble_runs_get_a_spread_table_per_model():
    """Runs labelled "ensemble: ..." (experiments/ensemble.toml): one row per model with the
    share reaching T, the failures by kind and the PI quartiles over the layouts, the paper's PI
    from the worlds' reference; no world sections, no overview rank."""
    model = load_world(ROOT / "worlds/model1.json")
    base = world_to_dict(model)
    worlds, runs = [], []
    for seed, (status, pi) in enumerate([("success", 1.05), ("success", 1.07), ("success", 1.09),
                                         ("local_minimum", None)], start=1):
        w = parse_world({**base, "name": f"model1_seed{seed:02d}"}, "x")
        worlds.append(w)
        r = make_record(w, "ensemble: dummy_target", 1, planner="dummy_target", status=status)
        r["performance_index"] = pi
        runs.append(r)
    runs.append(make_record(model, "dummy_target", 1, optimal_length=48.495))
    html = render_report(runs, world_docs([model, *worlds]), [], title="t")
    d = digest(html)
    assert [w["name"] for w in d["worlds"]] == ["model1"] and d["overview"] == ["dummy_target"]
    sec = re.search(r'id="ensemble-sec">(.*?)</section>', html, re.DOTALL).group(1)
    row = re.search(r'<td class="pl">model1</td>(.*?)</tr>', sec, re.DOTALL).group(1)
    cells = re.findall(r"<td>([^<]*)</td>", row)
    assert cells[:3] == ["4", "3/4", "local_minimum 1"]
    assert cells[3:8] == ["1.0500", "1.0600", "1.0700", "1.0800", "1.0900"]
    assert cells[8] == f"{model.reference['performance_index']:g}"


# ----------------------------------------------------------------------------- no local paths published

# An absolute path on a POSIX machine: "/home/...", "/tmp/...", ... (not "https://x/y", "</td>").
ABSOLUTE_PATH = re.compile(r"(?<![\w:/.~<-])/(?:home|root|tmp|work|Users|usr|var|opt|mnt|srv|private|data)/")


def absolute_paths(text: str, *local: Path) -> list[str]:
    """The absolute paths in ``text``: those of this machine (``local``, the checkout, the home
    directory) and anything shaped like one."""
    roots = {str(p) for p in (*local, ROOT, Path.home())} - {"/"}
    hits = [r for r in roots if r in text]
    hits += [text[max(0, m.start() - 30):m.end() + 30] for m in ABSOLUTE_PATH.finditer(text)]
    return hits


def test_public_paths_keeps_commands_readable_without_the_machine_layout(tmp_path, monkeypatch):
    from bench.report import public_paths

    monkeypatch.chdir(ROOT)
    cmd = f"bench run {ROOT}/worlds/model1.json --db={tmp_path}/r.sqlite -o {Path.home()}/x/report.html"
    assert public_paths(cmd) == "bench run worlds/model1.json --db=.../r.sqlite -o ~/x/report.html"
    for kept in ("https://json-schema.org/draft/2020-12/schema", "1/2 m/s and/or a / b", "</td>", "/"):
        assert public_paths(kept) == kept
    assert public_paths(r"C:\Users\me\w.json") == ".../w.json"


def _published_db(tmp_path):
    """The paper's worlds, loaded by absolute path, in a database whose experiment was typed
    with absolute paths, as a user's would be."""
    from bench.store import Store

    worlds = [load_world(ROOT / "worlds" / n) for n in ("model1.json", "wall_following.json")]
    runs = synthetic_runs(worlds, labels=("optimal", "dummy_target"))
    db = tmp_path / "paper.sqlite"
    with Store(db) as st:
        st.add_experiment({"id": "exp1", "name": "paper", "created": "2026-12-12T13:00:00Z",
                           "command": f"bench run {ROOT / 'worlds' / 'model1.json'} --db {db}",
                           "navbench_version": "0.1.0", "host": "testhost",
                           "spec": {"worlds": [str(w.source) for w in worlds], "seeds": [1]}})
        for w in worlds:
            st.add_world(w.content_hash, w.name, w.source, world_to_dict(w))
        for r in runs:
            st.add_config(r["planner_config_hash"], r["planner"], r["planner_version"], r["params"])
            st.add_run(RunRecord.from_dict(r))
    return db, worlds


def test_the_report_names_no_absolute_path(tmp_path):
    db, _worlds = _published_db(tmp_path)
    html = write_report(db, tmp_path / "out" / "paper.html").read_text(encoding="utf-8")
    assert "Dummy Targets and MATLAB simulations" in html  # the paper, cited by title
    assert absolute_paths(html, tmp_path) == []


def test_the_ompl_log_of_the_worlds_names_no_absolute_path(tmp_path):
    from bench.export import export_ompl_logs
    from bench.store import load_runs, load_worlds

    db, worlds = _published_db(tmp_path)
    logs = export_ompl_logs(load_runs(db), load_worlds(db), tmp_path / "paper.log")  # no experiment rows
    assert len(logs) == len(worlds)
    for log in logs:
        text = log.read_text(encoding="utf-8")
        assert "Dummy Targets and MATLAB simulations" in text
        assert absolute_paths(text, tmp_path) == [], log.name


def test_the_ompl_log_shortens_the_command_it_quotes(tmp_path):
    from bench.export import export_ompl_logs
    from bench.store import list_experiments, load_runs, load_worlds

    db, _ = _published_db(tmp_path)
    exps = {e["id"]: e for e in list_experiments(db)}
    for log in export_ompl_logs(load_runs(db), load_worlds(db), tmp_path / "paper.log", exps):
        assert absolute_paths(log.read_text(encoding="utf-8"), tmp_path) == [], log.name
