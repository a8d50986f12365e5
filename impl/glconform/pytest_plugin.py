"""pytest plugin (entry point `pytest11`): conformance runs of scene families against backends."""
