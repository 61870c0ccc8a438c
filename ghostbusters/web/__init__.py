"""The board in a web browser."""
