"""Study server and planners for mixed-initiative human-robot teaming research."""
