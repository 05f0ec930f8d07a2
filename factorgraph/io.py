"""Reading and writing standard model files: the UAI competition format and libDAI's ``.fg``.

Both formats number variables, not name them. A graph read from either names variable ``i`` (UAI
index, or libDAI label) ``"x{i}"``; factors take the graph's default names. Writing numbers the
variables by index (in ``.fg``, by ``i`` when every name is ``"x{i}"``, so labels survive a round
trip). Factors are written as plain tables (a :class:`~factorgraph.factor.ConditionalFactor` as its
table, axis order kept) and read back as :class:`~factorgraph.factor.Factor`.

UAI (https://uaicompetition.github.io/uci-2022/file-formats/):

- model ``.uai``: ``MARKOV`` or ``BAYES``; the number of variables and their cardinalities (which
  end their line: one too many is refused there, not read as the number of factors); the
  number of factors and each factor's scope (its size, then variable indices); then each table:
  its number of entries and the entries, the **last** scope variable changing fastest (C order).
  A ``BAYES`` table is read as the factor over its scope in that order (child last); it is written as
  ``MARKOV``.
- evidence ``.evid``: the number of observed variables, then ``index state`` pairs (the UAI 2014
  form); the older form with a leading sample count of 1 is also read.
- results: ``MAR`` (per variable, its cardinality then its marginal), ``PR`` (``log10 Z``),
  ``MAP`` (the number of variables, then each one's state). Written in the UAI 2014 form.

libDAI ``.fg`` (libDAI's ``doc.h``, "Factor graph (.fg) file format"): the number of factors, then per
factor its number of variables, their labels, their cardinalities, the number of non-zero entries and
``index value`` lines, the **first** variable changing fastest (Fortran order). Lines starting with
``#`` are comments. A variable that no factor holds has no place in ``.fg``, nor has evidence:
writing either is refused.

Writers take a path (the file is replaced) or an open text stream such as ``sys.stdout``. A
malformed file raises ValueError naming the file, the line and what was expected there.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterator
from typing import TextIO

import numpy as np

from .graph import FactorGraph
from .result import InferenceResult

PathLike = str | os.PathLike


class _Tokens:
    """The whitespace-separated tokens of a text, each with its line number; ``#`` comment lines skipped."""

    def __init__(self, text: str, source: str):
        self.source = source
        self._items: list[tuple[str, int]] = []
        for number, line in enumerate(text.splitlines(), start=1):
            if line.lstrip().startswith("#"):
                continue
            self._items.extend((token, number) for token in line.split())
        self._next = 0
        self._last_line = max(len(text.splitlines()), 1)

    @property
    def line(self) -> int:
        """The line of the next token (the last line at the end)."""
        return self._items[self._next][1] if self._next < len(self._items) else self._last_line

    def error(self, message: str, line: int | None = None) -> ValueError:
        return ValueError(f"{self.source} line {self.line if line is None else line}: {message}")

    def word(self, what: str) -> str:
        if self._next >= len(self._items):
            raise ValueError(f"{self.source} line {self._last_line}: file ends where {what} was expected")
        token = self._items[self._next][0]
        self._next += 1
        return token

    def integer(self, what: str, low: int = 0, high: int | None = None) -> int:
        line = self.line
        token = self.word(what)
        if not re.fullmatch(r"[+-]?\d+", token):
            raise self.error(f"expected {what} (an integer), got {token!r}", line)
        value = int(token)
        if value < low or (high is not None and value >= high):
            bound = f"[{low}, {high})" if high is not None else f">= {low}"
            raise self.error(f"{what} must be in {bound}, got {value}", line)
        return value

    def number(self, what: str) -> float:
        line = self.line
        token = self.word(what)
        try:
            value = float(token)
        except ValueError:
            raise self.error(f"expected {what} (a number), got {token!r}", line) from None
        if not np.isfinite(value) or value < 0:
            raise self.error(f"{what} must be finite and non-negative, got {token}", line)
        return value

    def left_on_line(self) -> int:
        """How many tokens remain on the line of the last token read."""
        line = self._items[self._next - 1][1]
        return sum(1 for _, number in self._items[self._next :] if number == line)

    def finish(self) -> None:
        if self._next < len(self._items):
            raise self.error(f"unexpected {self._items[self._next][0]!r} after the end of the content")

    def remaining(self) -> int:
        return len(self._items) - self._next


def _read_text(path: PathLike) -> tuple[str, str]:
    with open(path, encoding="utf-8") as handle:
        return handle.read(), os.fspath(path)


def _write_text(target: PathLike | TextIO, lines: Iterator[str]) -> None:
    """Write ``lines`` to ``target``: a path (the file is replaced) or an open text stream."""
    text = "\n".join(lines) + "\n"
    if hasattr(target, "write"):
        target.write(text)
        return
    with open(target, "w", encoding="utf-8") as handle:
        handle.write(text)


def _number(value: float) -> str:
    """Shortest text that reads back as the same float64."""
    return repr(float(value))


def read_uai(path: PathLike) -> FactorGraph:
    """The graph of a UAI model file (``MARKOV`` or ``BAYES``); see the module docstring."""
    tokens = _Tokens(*_read_text(path))
    kind_line = tokens.line
    kind = tokens.word("the network type")
    if kind not in ("MARKOV", "BAYES"):
        raise tokens.error(f"expected the network type MARKOV or BAYES, got {kind!r}", kind_line)
    count_line = tokens.line
    num_variables = tokens.integer("the number of variables", low=1)
    graph = FactorGraph()
    variables = [graph.add_variable(f"x{i}", tokens.integer(f"the cardinality of variable {i}", low=1))
                 for i in range(num_variables)]
    extra = tokens.left_on_line()
    if extra:
        raise tokens.error(f"the line of cardinalities lists {num_variables + extra}, but line {count_line} declares "
                           f"{num_variables} variables (the number of factors goes on a line of its own)")
    num_factors = tokens.integer("the number of factors")
    scopes = []
    for f in range(num_factors):
        line = tokens.line
        size = tokens.integer(f"the scope size of factor {f}", low=1)
        scope = [tokens.integer(f"a variable index in the scope of factor {f}", 0, num_variables) for _ in range(size)]
        if len(set(scope)) < size:
            raise tokens.error(f"factor {f} holds a variable twice in its scope {scope}", line)
        scopes.append(scope)
    for f, scope in enumerate(scopes):
        shape = tuple(variables[i].num_states for i in scope)
        line = tokens.line
        count = tokens.integer(f"the number of table entries of factor {f}")
        if count != int(np.prod(shape)):
            raise tokens.error(f"factor {f} over {shape} needs {int(np.prod(shape))} entries, got {count}", line)
        values = [tokens.number(f"entry {j} of factor {f}") for j in range(count)]
        graph.add_factor([variables[i] for i in scope], np.array(values).reshape(shape))
    tokens.finish()
    return graph


def write_uai(graph: FactorGraph, path: PathLike | TextIO) -> None:
    """Write ``graph``'s variables and factors as a UAI ``MARKOV`` model (evidence: :func:`write_evidence`)."""
    for factor in graph.factors:
        if len(set(factor.variables)) < len(factor.variables):
            raise ValueError(f"factor {factor.name!r} holds a variable twice, which a UAI scope cannot")

    def lines():
        yield "MARKOV"
        yield str(len(graph.variables))
        yield " ".join(str(v.num_states) for v in graph.variables)
        yield str(len(graph.factors))
        for factor in graph.factors:
            yield " ".join([str(len(factor.variables))] + [str(v.index) for v in factor.variables])
        for factor in graph.factors:
            yield ""
            yield str(factor.table.size)
            yield " ".join(_number(x) for x in factor.table.ravel(order="C"))

    _write_text(path, lines())


def read_evidence(path: PathLike, graph: FactorGraph) -> dict[str, int]:
    """The clamps of a UAI ``.evid`` file, ``{variable name: state}``, checked against ``graph``."""
    tokens = _Tokens(*_read_text(path))
    if tokens.remaining() % 2 == 0 and tokens.remaining() > 0:
        tokens.integer("the number of evidence samples (1)", low=1, high=2)
    count = tokens.integer("the number of observed variables")
    evidence = {}
    for _ in range(count):
        index = tokens.integer("an observed variable's index", 0, len(graph.variables))
        variable = graph.variables[index]
        evidence[variable.name] = tokens.integer(f"the state of {variable.name}", 0, variable.num_states)
    tokens.finish()
    return evidence


def write_evidence(graph: FactorGraph, path: PathLike | TextIO) -> None:
    """Write the clamps on ``graph`` as a UAI ``.evid`` file; ValueError for soft evidence."""
    pairs = []
    for v in graph.variables:
        vector = graph.evidence(v)
        if vector is None:
            continue
        if np.count_nonzero(vector) != 1 or vector.max() != 1.0:
            raise ValueError(f"evidence on {v.name} is soft (a likelihood); a .evid file holds only clamps")
        pairs.append(f"{v.index} {int(np.argmax(vector))}")
    _write_text(path, iter([" ".join([str(len(pairs)), *pairs])]))


def write_marginals(result: InferenceResult, path: PathLike | TextIO) -> None:
    """Write ``result``'s variable beliefs as a UAI ``MAR`` file."""
    layout = result.problem.layout
    parts = [str(layout.num_variables)]
    for v in result.problem.variables:
        belief = result.marginal(v)
        parts += [str(belief.size)] + [_number(x) for x in belief]
    _write_text(path, iter(["MAR", " ".join(parts)]))


def write_partition(result: InferenceResult, path: PathLike | TextIO) -> None:
    """Write ``result``'s ``log_z`` as a UAI ``PR`` file (base 10, as the format asks)."""
    _write_text(path, iter(["PR", _number(result.log_z / np.log(10.0))]))


def write_map(result: InferenceResult, path: PathLike | TextIO) -> None:
    """Write ``result``'s MAP assignment (needs ``semiring="max"``) as a UAI ``MAP`` file."""
    state = result.map_state()
    _write_text(path, iter(["MAP", " ".join([str(len(state))] + [str(s) for s in state.values()])]))


def read_marginals(path: PathLike) -> list[np.ndarray]:
    """The marginals of a UAI ``MAR`` file, one array per variable."""
    tokens = _result_tokens(path, "MAR")
    marginals = []
    for i in range(tokens.integer("the number of variables")):
        size = tokens.integer(f"the cardinality of variable {i}", low=1)
        marginals.append(np.array([tokens.number(f"entry {j} of variable {i}'s marginal") for j in range(size)]))
    tokens.finish()
    return marginals


def read_partition(path: PathLike) -> float:
    """The natural log of ``Z`` from a UAI ``PR`` file (which stores ``log10 Z``)."""
    tokens = _result_tokens(path, "PR")
    line = tokens.line
    token = tokens.word("log10 Z")
    try:
        value = float(token)
    except ValueError:
        raise tokens.error(f"expected log10 Z (a number), got {token!r}", line) from None
    tokens.finish()
    return value * np.log(10.0)


def read_map(path: PathLike) -> np.ndarray:
    """The assignment of a UAI ``MAP`` file, shape ``(V,)``."""
    tokens = _result_tokens(path, "MAP")
    count = tokens.integer("the number of variables")
    states = np.array([tokens.integer(f"the state of variable {i}") for i in range(count)], dtype=np.int64)
    tokens.finish()
    return states


def _result_tokens(path: PathLike, header: str) -> _Tokens:
    tokens = _Tokens(*_read_text(path))
    line = tokens.line
    found = tokens.word(f"the header {header}")
    if found != header:
        raise tokens.error(f"expected the header {header}, got {found!r}", line)
    return tokens


def read_fg(path: PathLike) -> FactorGraph:
    """The graph of a libDAI ``.fg`` file; variables in increasing label order, named ``"x{label}"``."""
    tokens = _Tokens(*_read_text(path))
    blocks = []
    states: dict[int, tuple[int, int]] = {}
    for f in range(tokens.integer("the number of factors")):
        line = tokens.line
        size = tokens.integer(f"the number of variables of factor {f}", low=1)
        labels = [tokens.integer(f"a variable label of factor {f}") for _ in range(size)]
        if len(set(labels)) < size:
            raise tokens.error(f"factor {f} holds a variable twice: labels {labels}", line)
        shape = []
        for label in labels:
            card_line = tokens.line
            card = tokens.integer(f"the cardinality of variable {label}", low=1)
            if label in states and states[label][0] != card:
                raise tokens.error(
                    f"variable {label} has {card} states here but {states[label][0]} at line {states[label][1]}",
                    card_line,
                )
            states.setdefault(label, (card, card_line))
            shape.append(card)
        entries = int(np.prod(shape))
        table = np.zeros(entries)
        for _ in range(tokens.integer(f"the number of non-zero entries of factor {f}")):
            index = tokens.integer(f"a table index of factor {f}", 0, entries)
            table[index] = tokens.number(f"the value at index {index} of factor {f}")
        blocks.append((labels, table.reshape(shape, order="F")))
    tokens.finish()
    graph = FactorGraph()
    for label in sorted(states):
        graph.add_variable(f"x{label}", states[label][0])
    for labels, table in blocks:
        graph.add_factor([f"x{label}" for label in labels], table)
    return graph


def write_fg(graph: FactorGraph, path: PathLike | TextIO) -> None:
    """Write ``graph`` as a libDAI ``.fg`` file (non-zero entries only, full float64 precision)."""
    held = {v.index for factor in graph.factors for v in factor.variables}
    lonely = [v.name for v in graph.variables if v.index not in held]
    if lonely:
        raise ValueError(f"variables {lonely} are in no factor, which a .fg file cannot hold")
    observed = [v.name for v in graph.variables if graph.evidence(v) is not None]
    if observed:
        raise ValueError(f"variables {observed} carry evidence, which a .fg file cannot hold; clear it first")
    for factor in graph.factors:
        if len(set(factor.variables)) < len(factor.variables):
            raise ValueError(f"factor {factor.name!r} holds a variable twice, which a .fg file cannot hold")
    numbered = all(re.fullmatch(r"x\d+", v.name) for v in graph.variables)
    label = {v.index: (int(v.name[1:]) if numbered else v.index) for v in graph.variables}

    def lines():
        yield str(len(graph.factors))
        for factor in graph.factors:
            flat = factor.table.ravel(order="F")
            nonzero = np.nonzero(flat)[0]
            yield ""
            yield str(len(factor.variables))
            yield " ".join(str(label[v.index]) for v in factor.variables)
            yield " ".join(str(v.num_states) for v in factor.variables)
            yield str(nonzero.size)
            yield from (f"{j} {_number(flat[j])}" for j in nonzero)

    _write_text(path, lines())
