"""pamgen.rig: an independent truth plant of the rig, in Python (the specification) and C.

It shares no code with the controller's model (:mod:`pamgen.model`): the physics are written
again from the paper and the literature, with structural effects the controller does not know
(``docs/simulation.md``).
"""
