"""The README's main job as a user runs it: default tables built on first use, the
paper example planned with both policies, JSON read by a script."""
import json


def plan(cost_tables, policy):
    proc = cost_tables("plan", "--policy", policy, "--start", "0,0,0,4", "--goal", "5.1,24.9",
                       "--radius", "0.5", "--json")
    return json.loads(proc.stdout)


def test_paper_example_both_policies_reach_hover_and_robust_is_slower(cost_tables):
    nominal = plan(cost_tables, "nominal")
    robust = plan(cost_tables, "robust")
    for p in (nominal, robust):
        assert p["reached"] is True
        assert p["final"]["trim"] == 1  # hover
        assert p["final_error_m"] <= 0.5
        assert abs(sum(a["duration_s"] for a in p["actions"]) - p["predicted_time_s"]) < 1e-6
    # The paper: 9.45 s nominal against 15.10 s robust; ours differ in value, not in order.
    assert robust["predicted_time_s"] > nominal["predicted_time_s"]
    assert robust["table_time_s"] > nominal["table_time_s"]


def test_cached_default_table_is_reused_and_valid(cost_tables):
    plan(cost_tables, "robust")  # builds on first use if needed
    proc = cost_tables("plan", "--policy", "robust", "--start", "0,0,90,1", "--goal", "-3,2", "--json")
    assert "building" not in proc.stderr, "the cached table should be reused"
    assert json.loads(proc.stdout)["reached"] is True


def test_unknown_trim_is_an_error_not_a_crash(cost_tables):
    proc = cost_tables("plan", "--policy", "nominal", "--start", "0,0,0,42", "--goal", "1,1", check=False)
    assert proc.returncode == 1
    assert "trim 42 is not in library" in proc.stderr
    assert "panicked" not in proc.stderr
