"""Discrete-time control Lyapunov and control barrier functions (Agrawal & Sreenath, RSS 2017).

Two stacks that never import each other, on a shared base (:mod:`controllers.errors`,
:mod:`controllers.results`, :mod:`controllers.angles`, :mod:`controllers.rates`):

- :mod:`controllers.cbf`: the CLF/CBF library of Sections II-III;
- :mod:`controllers.navigation`: the footstep planner of Section IV.

``controllers`` imports neither :mod:`robot` nor :mod:`app` (tested).
"""
