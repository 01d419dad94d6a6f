"""Teaching by a person: the session core (session.py) and the page served by teach_node (web.py, static/)."""
