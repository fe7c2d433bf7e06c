"""Scene catalogue (object variants, table regions, camera) and the seeded scene sampler."""
