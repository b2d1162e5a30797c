"""Multi-run experiments: the ablation, the robustness map, the sweep, the MuJoCo
calibration and the benchmarks."""
