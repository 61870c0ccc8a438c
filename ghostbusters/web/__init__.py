"""The board in a web page (``ghostbusters serve``) and a classroom playing it at once."""
