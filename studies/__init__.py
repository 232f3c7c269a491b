"""Studies on the composed system: the monolithic reference and the co-simulation accuracy.

* `studies.scenario_values`: read a scenario archive (or folder) into per-component parameter
  values (FMU start values, overridden by the bound SSV values and `--set` overrides) and check
  that it has the standard wiring of ssp/generate.py.
* `studies.monolithic`: the same equations of every component assembled into one stiff ODE,
  integrated with scipy's Radau (the yardstick for the co-simulation).
* `studies.accuracy`: the co-simulation error against the communication step
  (`python -m studies.accuracy`).
"""
