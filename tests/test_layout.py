"""The agent crate's layout rules that a grep can keep (issue 27, ARCHITECTURE.md): no
source file over 500 lines, no function over 80 lines unless its doc comment says why
("Long:"), and set-points built only where the link bounds them. Functions already over the
limit are listed with their length: the list may only shrink."""
import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parent.parent
AGENT_SRC = ROOT / "agent" / "src"

MAX_FILE_LINES = 500
MAX_FN_LINES = 80
# Still to split, at most this long: (file, function) -> lines (empty: every function is
# under the limit or says why).
NOT_YET_SPLIT: dict = {}

FN = re.compile(r"^(\s*)(pub(\([^)]*\))? )?(async )?fn (\w+)")


def functions(path):
    """(name, first line, length, doc comment) of every function with a body."""
    lines = path.read_text().split("\n")
    for i, line in enumerate(lines):
        m = FN.match(line)
        if not m or line.rstrip().endswith(";"):
            continue
        indent = m.group(1)
        end = next((j for j in range(i + 1, len(lines)) if lines[j] == indent + "}"), None)
        if end is None:
            continue
        k = i
        while k > 0 and lines[k - 1].strip().startswith(("///", "#[", "//")):
            k -= 1
        yield m.group(5), i + 1, end - i + 1, "\n".join(lines[k:i])


def sources():
    return sorted(p for p in AGENT_SRC.rglob("*.rs"))


def test_no_agent_source_file_is_over_500_lines():
    long = {str(p.relative_to(AGENT_SRC)): n for p in sources() if (n := len(p.read_text().split("\n")) - 1) > MAX_FILE_LINES}
    assert not long, f"files over {MAX_FILE_LINES} lines: {long}"


def test_no_agent_function_is_over_80_lines_unless_its_comment_says_why():
    found = {}
    for p in sources():
        if p.name == "tests.rs" or "tests" in p.parts:
            continue
        for name, line, n, doc in functions(p):
            if n > MAX_FN_LINES and "Long:" not in doc:
                found[(str(p.relative_to(AGENT_SRC)), name)] = (line, n)
    grown = {k: v for k, v in found.items() if k not in NOT_YET_SPLIT or v[1] > NOT_YET_SPLIT[k]}
    assert not grown, f"functions over {MAX_FN_LINES} lines without a 'Long:' comment: {grown}"


def test_the_parser_finds_a_long_function():
    """The check above can fail: a made-up long function is found."""
    probe = ROOT / "target" / "layout-probe.rs"
    probe.parent.mkdir(exist_ok=True)
    probe.write_text("/// A probe.\npub(super) async fn probe() {\n" + "    let _ = 1;\n" * 90 + "}\n")
    assert [(name, n) for name, _, n, _ in functions(probe)] == [("probe", 92)]


def test_velocity_and_position_set_points_are_built_only_where_the_link_bounds_them():
    builders = [str(p.relative_to(AGENT_SRC)) for p in sources()
                if "MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA" in p.read_text()]
    assert builders == ["link/setpoint.rs"], builders


def test_only_the_link_touches_the_vehicle_state():
    outside = [str(p.relative_to(AGENT_SRC)) for p in sources()
               if "link" not in p.parts and re.search(r"\.state\.lock\(\)", p.read_text())]
    assert not outside, outside


def test_the_agent_readme_says_what_is_in_under_150_lines():
    """Issue 27: the README states the tool, its interface and today's figures; the history
    of measurements lives in docs/results.md."""
    lines = (ROOT / "agent" / "README.md").read_text().split("\n")
    assert len(lines) - 1 < 150, f"agent/README.md has {len(lines) - 1} lines"
