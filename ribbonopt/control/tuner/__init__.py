"""The tuner: one ``tune()``, its strategies, the NLP, the starts, the adversary, the objectives and the result."""
