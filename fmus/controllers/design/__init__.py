"""Controller design tools (linear analysis, gain rules, open-loop plots); not bundled into FMUs."""
