"""The values every stage shares: shapes, frames, tessellations, records, errors and the built-in example."""
