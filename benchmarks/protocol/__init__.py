"""The scoring protocol: agents and plug-ins, rollouts, conditions, selection, evaluation and statistics."""
