"""Build tooling, apart from the master: the FMUs (pythonfmu's builder, then our export library,
fmus/export/, and the documentation pass), the scenario archives (SSP writing and packing), the
README variable tables, the environment for non-Python FMI hosts and the demo. `harness build`,
`harness env` and `harness demo` dispatch here."""
