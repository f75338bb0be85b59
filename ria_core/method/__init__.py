"""The method: what the paper describes, and the baselines beside it.

For readers of the algorithm. One module per concept: the configuration of a run (``config``,
with the one knob of problem size) and the methods table (``methods``: which parts and loss
terms each method uses); the data (``data``: trajectories, the batches of segments); the
networks (``networks``: encoder g, ensemble f, relational heads); the dynamics wrapper that joins
them (``dynamics``); collecting episodes (``rollout``); the intervention (``intervention``: CDE,
ACDE, the similarity weights w); the losses (``losses``) and the objective that sums them per
method (``objective``); TMCL's multi-head model (``tmcl``); and building a model or an agent from
a config (``factory``). The training loop that runs it all, Algorithm 1, writes run folders, so
it lives with the experiment (:mod:`ria_core.experiment.training`).
"""
