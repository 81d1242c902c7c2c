"""swarm-isac."""
