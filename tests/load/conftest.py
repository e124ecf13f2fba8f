"""The locustfile runs inside locust (which monkey-patches the process with gevent), never
inside pytest: not collected."""

collect_ignore = ["locustfile.py"]
