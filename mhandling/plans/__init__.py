"""Plans: the plan types (each action keeps its step), the merged commands (the one
step-to-action rule), the validation rules V0 to V3 and Gantt charts."""
