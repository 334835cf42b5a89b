"""The one exception of the client.

Scripts catch a single type whatever went wrong: the server answered an RFC
9457 problem (4xx/5xx over REST, or a ``{"type":"error"}`` message on a
stream), or the server could not be reached at all (``status`` is None then).
"""
from __future__ import annotations

# Problem types (urn:formation:problem:<slug>) that mean "no stabilizer for
# this input", as opposed to an invalid request (api/openapi.json, POST
# /api/v1/stabilizers 422).
NO_STABILIZER_SLUGS = ("proved-impossible", "stabilizer-not-found", "gamma-too-small")


class FormationError(Exception):
    """A problem answered by the server, or a transport failure.

    status:  the HTTP status (the problem's ``status`` on a stream), or None
             when the server could not be reached or the connection broke.
    problem: the server's problem details as parsed, {} if there were none.
    title, detail: from the problem, or describing the transport failure.
    fields:  problem["errors"] (each {pointer, detail}), or [].
    """

    def __init__(self, status: int | None, problem: dict | None = None,
                 title: str = "", detail: str = ""):
        self.status = status
        self.problem = dict(problem or {})
        self.title = self.problem.get("title", title) or title
        self.detail = self.problem.get("detail", detail) or detail
        self.fields = list(self.problem.get("errors") or [])
        super().__init__(self._message())

    @classmethod
    def unreachable(cls, url: str, reason) -> "FormationError":
        """The server did not answer (refused, reset, timed out, DNS...)."""
        return cls(None, title="cannot reach the server", detail="%s: %s" % (url, reason))

    @property
    def type(self) -> str:
        """The problem's type URI ("" without a problem body)."""
        return self.problem.get("type", "")

    @property
    def no_stabilizer(self) -> bool:
        """True when the server says no stabilizer exists or none was found."""
        return any(self.type.endswith(":" + slug) for slug in NO_STABILIZER_SLUGS)

    def _message(self) -> str:
        head = self.title or "error"
        if self.status is not None:
            head += " (%d)" % self.status
        text = head + (": " + self.detail if self.detail else "")
        for field in self.fields:
            text += "\n  %s: %s" % (field.get("pointer", ""), field.get("detail", ""))
        return text
