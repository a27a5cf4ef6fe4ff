def sweep(*a, **k):
    raise RuntimeError("later")
