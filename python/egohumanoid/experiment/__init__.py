"""The paper's study: plans -> datasets, trainings, evaluations; status; report -> docs/results."""
