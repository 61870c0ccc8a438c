"""Ways to show a game: the text board here, the pygame board in its own module."""
