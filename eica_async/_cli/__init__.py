"""The eica command and its tools (private; plugins use eica_async.commands)."""
