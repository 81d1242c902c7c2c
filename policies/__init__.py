"""The shipped policies, installed as the package ``swarm_isac_policies``: one folder each with
``manifest.json`` and ``policy.pt`` (see README.md; found by ``swarm_isac.policies``)."""
