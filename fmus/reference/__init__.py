"""Reference results of the FMUs, like the Reference-FMUs' `<Model>_ref.csv` (not model code: no FMU
bundles this package).

Each FMU folder has a `reference/` sub-package whose `result.py` defines one fixed `Case` (parameters,
an input sequence) and computes every output by an independent path (a different formulation, an
analytic solution, the readable numpy law); `fmus.reference.results` writes `<Model>_in.csv` and
`<Model>_ref.csv` beside the FMU's README and runs a built FMU on the same case; `fmus.reference.plot`
draws one FMU's outputs against its reference (the README figure).
"""
