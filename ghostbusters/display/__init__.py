"""Ways to show a game.

- ``text`` -- the text board (no pygame).
- ``render`` -- the one frame renderer: frames as numpy RGB images, no window needed.
- ``frame`` -- what one frame shows: the core every view has, plus overlay objects.
- ``board_view`` -- one board's view: a ``camera`` (zoom, pan, cell <-> pixel), the
  ``layers`` that draw themselves and own their legend entries, a ``status_bar``, sharing a
  ``style`` (hues, fonts); ``colours`` -- beliefs to colours (the belief scales), palettes;
  ``defaults`` -- what every view starts with (the window's, ``snapshot``'s and ``show()``'s
  defaults); ``pygame_import``.
- ``shell``, ``window_base`` -- the registered views, their key tables, the interactive loop.
- ``window`` (play, compare), ``bust``, ``replay_view``, ``stationary_view`` -- the views.
- ``live`` -- the live teaching controls; ``export`` -- every file written, and animations.
- ``ghostbusters play`` and ``snapshot`` (each view's options) are
  :mod:`ghostbusters.commands.play`'s (outside this package).
"""
