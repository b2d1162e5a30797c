"""Questions asked of finished reports (drops, the arena map, segment margins) and
static analyses (the capacity map, the grasp trace)."""
