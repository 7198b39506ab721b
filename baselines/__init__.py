"""Scripted baseline policies (the paper's consensus laws and others).

A baseline reads only the observation, through the environment's documented layout, and whatever
memory it keeps itself; it never holds a reference to the environment. The policies arrive with
the environment's observation layout (see the issue tracker); this package is their home.
"""
