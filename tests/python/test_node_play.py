"""Issue 18: `corrmon play BAG --rate 10` into `corrmon run` yields what `corrmon replay` gives.

Each scenario runs inside one `tests/netns.sh` (node_scenario.py): the node (modes off) and
`corrmon play`, then SIGINT to the node. The node's final `sections.jsonl` and `alerts.jsonl`
must equal `corrmon replay BAG --line LINE --modes off`'s as multisets once `header` (the
decision's receive-time stamp) is dropped; for the blind bag of `blindgen.py` the hidden truth
is judged right on the node's outputs with test_blind.py's own checks.
"""

from __future__ import annotations

import html.parser

import pytest

import blindgen
import nodekit
import test_blind as tb

RATE = "10"


@pytest.fixture(scope="module")
def blind_bag(tmp_path_factory):
    """The blind `basic` case (about 45 s of data, no dropouts) and its replay."""
    work = tmp_path_factory.mktemp("blind_basic")
    truth = blindgen.generate(blindgen.CASES["basic"](), work)
    nodekit.replay(truth["bag"], truth["line"], work / "replay")
    return truth, work / "replay"


@pytest.fixture(scope="module")
def demo_replay(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo_replay")
    nodekit.replay(nodekit.DEMO_BAG, nodekit.DEMO_LINE, out)
    return out


def play_into_node(work, bag, line, inputs):
    out = work / "out"
    params = nodekit.write_params(work / "params.yaml", line, out, inputs)
    b = nodekit.binaries()
    result = nodekit.run_scenario(
        work,
        ["--params", str(params)],
        [[str(b["corrmon"]), "play", str(bag), "--rate", RATE]],
    )
    nodekit.assert_clean_exit(result)
    print(
        f"\n{bag.name if hasattr(bag, 'name') else bag} inputs={inputs}: scenario "
        f"{result['netns_wall_s']:.1f} s wall (play {result['publishers'][0]['wall_s']:.1f} s, "
        f"node shutdown {result['node_shutdown_s']:.1f} s)"
    )
    return result, nodekit.jsonl(out / "sections.jsonl"), nodekit.jsonl(out / "alerts.jsonl")


class _ReportRows(html.parser.HTMLParser):
    """Record rows, alert rows and plots of a report.html (the standard library's parser)."""

    def __init__(self):
        super().__init__()
        self.records, self.alerts, self.plots = set(), set(), []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "tr" and "data-sensor" in a:
            self.records.add((a["data-section"], int(a["data-passage"]), a["data-rail"], a["data-sensor"]))
        elif tag == "tr" and "data-alert-id" in a:
            self.alerts.add(a["data-alert-id"])
        elif tag == "figure" and "data-plot" in a:
            self.plots.append((a["data-plot"], a.get("data-section"), a.get("data-rail")))


def report_rows(path):
    p = _ReportRows()
    p.feed(path.read_text())
    return p


def assert_equals_replay(sections, alerts, replay_dir):
    r_sections = nodekit.jsonl(replay_dir / "sections.jsonl")
    r_alerts = nodekit.jsonl(replay_dir / "alerts.jsonl")
    assert r_sections, "replay wrote no section records"
    a, b = nodekit.without_header(sections), nodekit.without_header(r_sections)
    assert a == b, nodekit.diff(a, b, "sections.jsonl")
    a, b = nodekit.without_header(alerts), nodekit.without_header(r_alerts)
    assert a == b, nodekit.diff(a, b, "alerts.jsonl")


@pytest.mark.parametrize("inputs", ["reliable", "sensor_data"])
def test_demo_played_into_node_equals_replay(tmp_path, demo_replay, inputs):
    _, sections, alerts = play_into_node(
        tmp_path, nodekit.DEMO_BAG, nodekit.DEMO_LINE, inputs
    )
    assert alerts, "the demo bag has a corrugated curve: expected alerts"
    assert_equals_replay(sections, alerts, demo_replay)
    # report.html at shutdown, from the same final state as the replay's.
    node_page = report_rows(tmp_path / "out" / "report.html")
    replay_page = report_rows(demo_replay / "report.html")
    assert node_page.records == {(r["section_id"], r["passage"], r["rail"], r["sensor_id"]) for r in sections}
    assert node_page.records == replay_page.records
    assert node_page.plots == replay_page.plots and len(node_page.plots) > 1


def test_blind_bag_played_into_node_equals_replay_and_truth(tmp_path, blind_bag):
    truth, replay_dir = blind_bag
    _, sections, alerts = play_into_node(
        tmp_path, nodekit.Path(truth["bag"]), nodekit.Path(truth["line"]), "reliable"
    )
    assert_equals_replay(sections, alerts, replay_dir)
    run = {"case": "basic", "truth": truth, "sections": sections, "alerts": alerts}
    tb.test_hidden_defects_are_top3_peaks_with_a_level(run)
    tb.test_no_alert_on_a_clean_rail(run)
    tb.test_records_are_incomplete_exactly_where_samples_were_lost(run)
