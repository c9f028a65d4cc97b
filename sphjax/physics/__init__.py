"""Physical terms: each a pure function of arrays with its equation in the docstring."""
