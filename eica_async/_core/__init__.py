"""The runtime's core (private: import the public names from eica_async)."""
