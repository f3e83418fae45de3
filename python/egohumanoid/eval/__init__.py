"""``egohumanoid eval``: trials of policies on the paper's tasks, scored stage by stage (issue 9 §4)."""
