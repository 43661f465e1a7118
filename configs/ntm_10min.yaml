# Ten minutes of IEC normal turbulence (Kaimal, category B) near rated, NREL 5-MW.
# Run from the repo root: windtwin simulate --config configs/ntm_10min.yaml --plots out/ntm_10min
# Relative paths in this file are relative to this file: the bag is <repo>/bags/ntm_10min.mcap.
duration_s: 600.0
wind:
  type: ntm
  speed: 11.4
  turbulence_category: B
  seed: 7
  scale_to_sigma: true
outputs:
  bag: ../bags/ntm_10min.mcap
