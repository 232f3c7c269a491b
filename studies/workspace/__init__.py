"""The paper's open question across the whole workspace: `python -m studies.workspace` (docs/WORKSPACE.md).

reach.py: the workspace (limits, volume); linear.py: the linear map per pose and payload; cosim.py:
the co-simulated sample and its linear prediction; study.py: the Dask orchestration; figures.py.
"""
