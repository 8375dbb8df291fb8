"""The Pareto plot is written headless (Agg) and holds what it was given."""

from uttg_collect.evaluation.plots import plot_pareto


def test_pareto_png_is_written(tmp_path):
    path = tmp_path / "pareto.png"
    points = {"linear": (40.0, 1.2), "oneeuro:min_cutoff=1:beta=16": (56.0, 0.86), "uttg-smooth": (71.0, 1.03)}
    curves = {
        "oneeuro min_cutoff 1, beta sweep": [(45.5, 0.96), (56.0, 0.86), (78.0, 0.75)],
        "causal-LTI frontier": [(20.0, 1.5), (40.0, 1.1), (80.0, 0.7)],
        "empty": [],
    }
    plot_pareto(path, "clean@25", points, curves)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 20_000
