# IEC 61400-1 extreme operating gust (class I, category B) at rated wind, NREL 5-MW, baseline
# controller. Run from the repo root: windtwin simulate --config configs/eog_rated.yaml --plots out/eog_rated
# (or live: windtwin up --config configs/eog_rated.yaml, which records to outputs.bag as well).
# Relative paths in this file are relative to this file: the bag is <repo>/bags/eog_rated.mcap.
duration_s: 40.0
wind:
  type: eog
  speed: 11.4
  t_start: 10.0
  iec_class: I
  turbulence_category: B
outputs:
  bag: ../bags/eog_rated.mcap
