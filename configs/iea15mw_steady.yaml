# The IEA-15-240-RWT in steady wind below rated with its tuned baseline controller.
# Run from the repo root: windtwin simulate --config configs/iea15mw_steady.yaml --out bags/iea15mw_steady.mcap
turbine: iea15mw
duration_s: 30.0
wind:
  type: steady
  speed: 9.0
