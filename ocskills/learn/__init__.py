"""Learning: policy search, model learning, regression and value-based RL.

Subpackages (imported on demand, none is loaded by ``import ocskills.learn``):

``ocskills.learn.policy_search``
    Episodic policy search over a bounded parameter vector (thesis ch. 8.2.4 and ch. 9): the
    ask/tell interfaces (:class:`~ocskills.learn.policy_search.PolicySearch`, contextual
    :class:`~ocskills.learn.policy_search.ContextualPolicySearch`), the unit-cube
    scaling :class:`~ocskills.learn.policy_search.BoxSpace`, evaluation averaged over noisy
    roll-outs, the optimization loop, CMA-ES (through pycma) and PI2.
``ocskills.learn.model_learning``
    Dynamics model learning (locally weighted regression, thesis ch. 8.2.3).
``ocskills.learn.regression``
    Regressors shared by value functions and model learning (LWR, extra-trees, MLP, tables).
``ocskills.learn.value``
    Value-based RL for continuous actions (ch. 4): fitted Q-iteration, the CE baselines, AWR and
    LAWER.
"""
