"""The board in a web page: ``ghostbusters serve`` (the ``[web]`` extra: Starlette, uvicorn).

- :mod:`~ghostbusters.web.protocol` -- the messages a page may send (a schema each, checked
  before anything acts on them) and the ones the server sends back.
- :mod:`~ghostbusters.web.session` -- one session per browser tab: the very view object the
  pygame window uses (:mod:`ghostbusters.display.shell`'s views), drawn on an off-screen
  Surface; a page's keys and clicks go through the view's own key table and click handler,
  and the frame its one renderer drew goes back as a PNG, with a small JSON state. The
  :class:`~ghostbusters.web.session.SessionManager` bounds them and calls an optional observer.
- :mod:`~ghostbusters.web.app` -- the ASGI app (``create_app``): the page, its static files
  (from this package only) and the ``/ws`` websocket; :func:`~ghostbusters.web.app.serve`
  runs it under uvicorn.
- :mod:`~ghostbusters.web.classroom`, :mod:`~ghostbusters.web.class_store`,
  :mod:`~ghostbusters.web.class_routes` -- ``serve --class NAME``: the class (join code,
  instructor token, the current game for every tab, next game), its SQLite file (a row
  committed as each game ends) and its routes (the instructor page, the join code's gate).
- :mod:`~ghostbusters.web.replay_page` -- ``replay --html``: one self-contained page (no server)
  that scrubs a record through the replay view's own frames.
- ``static/`` -- the page (HTML, JS, CSS): it draws the frames it is sent and forwards input;
  ``instructor.*`` the instructor's page.

Nothing below this package imports it; it imports Starlette and uvicorn only when serving.
"""

#: Where ``serve --class`` keeps its class files (a constant here, so that the command line's
#: defaults do not load SQLite).
DEFAULT_CLASS_DIR = "classes"
