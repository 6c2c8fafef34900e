"""Plants written as equations in a config (parsed as data, never executed)."""
