"""Learning: policy search and model learning.

Subpackages (imported on demand, none is loaded by ``import ocskills.learn``):

``ocskills.learn.policy_search``
    Episodic policy search over a bounded parameter vector (thesis ch. 8.2.4 and ch. 9): the
    ask/tell interfaces (:class:`~ocskills.learn.policy_search.PolicySearch`, contextual
    :class:`~ocskills.learn.policy_search.ContextualPolicySearch`), the unit-cube
    scaling :class:`~ocskills.learn.policy_search.BoxSpace`, evaluation averaged over noisy
    roll-outs, the optimization loop, CMA-ES (through pycma) and PI2.
``ocskills.learn.model_learning``
    Dynamics model learning (locally weighted regression, thesis ch. 8.2.3).
"""
