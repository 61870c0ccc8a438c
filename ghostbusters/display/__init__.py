"""Ways to show a game.

- ``text`` -- the text board (no pygame).
- ``render`` -- the one frame renderer: frames as numpy RGB images, no window needed.
- ``board_view``, ``colours`` -- drawing one board's frame; beliefs to colours, palettes.
- ``shell``, ``window_base`` -- the registered views, their key tables, the interactive loop.
- ``window`` (play, compare), ``bust``, ``replay_view``, ``stationary_view`` -- the views.
- ``live`` -- the live teaching controls; ``export`` -- every file written, and animations.
- ``ghostbusters play`` and ``snapshot`` are :mod:`ghostbusters.commands.play`'s (outside this package).
"""
