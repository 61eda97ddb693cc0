"""Set-of-Marks grounding: an instruction against numbered regions of a frame -> kappa per mark (Eq. 5).

Region proposals (regions.py) are numbered 1..N and drawn on the frame (`draw.draw_marks`); a
grounder scores each mark against the instruction:
- `ChatGrounder`: a vision-language model behind an OpenAI-compatible chat-completions API (the
  paper's GPT-4o, or a local vLLM / Ollama server), shown the marked frame and asked for JSON
  {"scores": [{"mark": n, "score": 0..1}, ...]} under a strict JSON schema;
- `OfflineGrounder` (default): the instruction parsed (`referring`) and checked against each
  mark's kind, colour and place among the other marks and named landmarks, combined with the
  MiniLM similarity of the instruction to the mark's description (regions.describe_regions, with
  OCR text) by fitted logistic models (`kappa`, `calibration`).
Both give kappa on one scale: the probability that the mark is something the words refer to, so
marks that fit the words equally (four blue cups for "the blue cup") get equal, high kappa.
Marks reach the POMDP's map through the camera model (`mark_cells`): the bottom centre of a
mark's box, taken to stand on the floor, is cast onto the floor plane z = 0 of the map.
"""

from __future__ import annotations

import base64
import json
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from .calibration import KIND_CLASSES, SHOW_THRESHOLD, Calibration, load_calibration
from .camera import CameraPose, Intrinsics, cells_of
from .embeddings import Embedder, default_embedder, similarity
from .kappa import (
    Frame,
    Landmarks,
    MarkEvidence,
    colour_log_probability,
    inside_fraction,
    lookalike,
    person_boxes,
    region_features,
    relation_log_probability,
)
from .referring import Referring, parse_referring
from .regions import Region, attach_text, box_iou, describe_regions, propose_regions, read_text
from .settings import PerceptionSettings


class GroundingError(ValueError):
    """A grounder that failed: an unreachable API, or an answer that is not the expected JSON."""


class Grounder(Protocol):
    name: str

    def score(self, rgb: np.ndarray, regions: Sequence[Region], instruction: str) -> np.ndarray:
        """kappa in [0, 1] for each region, shape (len(regions),)."""
        ...


@dataclass(frozen=True)
class Grounding:
    """The marks of one frame and their kappa against an instruction."""

    instruction: str
    regions: tuple[Region, ...]
    kappa: np.ndarray  # (N,)
    descriptions: tuple[str, ...]  # what the offline grounder compared; empty for a chat grounder
    grounder: str

    @property
    def best(self) -> int | None:
        """Index of the best-matching mark (mark number best + 1), or None without marks."""
        return int(np.argmax(self.kappa)) if len(self.kappa) else None

    def shown(self, threshold: float = SHOW_THRESHOLD, max_overlap: float = 0.3) -> list[int]:
        """Indices of the marks worth drawing: kappa >= threshold, and of marks that overlap
        (IoU > max_overlap) only the one with the highest kappa; best first."""
        kept: list[int] = []
        for i in np.argsort(-self.kappa, kind="stable").tolist():
            if self.kappa[i] < threshold:
                break
            if all(box_iou(self.regions[i].box, self.regions[k].box) <= max_overlap for k in kept):
                kept.append(i)
        return kept


class OfflineGrounder:
    """Parse the instruction and score every mark with the calibrated model (module docstring)."""

    name = "offline"

    def __init__(
        self,
        embedder: Embedder | None = None,
        calibration: Calibration | None = None,
        landmark_pool: int = 60,
    ) -> None:
        self._embedder = embedder
        self.calibration = calibration or load_calibration()
        self._landmark_pool = landmark_pool

    def load(self) -> None:
        """The sentence-embedding model, loaded now rather than on the first frame."""
        self._embedder = self._embedder or default_embedder()

    def describe(self, rgb: np.ndarray, regions: Sequence[Region]) -> list[str]:
        return describe_regions(regions, (rgb.shape[1], rgb.shape[0]))

    def score(self, rgb: np.ndarray, regions: Sequence[Region], instruction: str) -> np.ndarray:
        evidence, q = self.evidence(rgb, regions, parse_referring(instruction))
        return self.calibration.referent(evidence, q)

    def evidence(
        self, rgb: np.ndarray, regions: Sequence[Region], referring: Referring
    ) -> tuple[MarkEvidence, np.ndarray]:
        """What the calibrated model combines for each mark, and q (P(mark fits the noun phrase))."""
        cache = _FrameCache(rgb)
        inputs = self.noun_phrase_inputs(regions, referring, cache)
        q = self.calibration.noun_phrase(inputs)
        landmarks = {lm: self._landmarks(regions, lm, cache) for lm in _landmark_phrases(referring)}
        frame = Frame(tuple(regions), (rgb.shape[1], rgb.shape[0]))
        log_relations = relation_log_probability(frame, referring.relations, q, landmarks)
        cosine = similarity(referring.text, self.describe(rgb, regions), self._embedder)
        with_text = [i for i, r in enumerate(regions) if r.text]
        text = np.zeros(len(regions))
        if with_text:
            said = [f'the text "{regions[i].text}"' for i in with_text]
            text[with_text] = similarity(referring.text, said, self._embedder)
        log_kind, log_colour, log_lookalike = inputs.T
        return MarkEvidence(log_kind, log_colour, log_lookalike, log_relations, cosine, text), q

    def noun_phrase_inputs(
        self, regions: Sequence[Region], referring: Referring, cache: _FrameCache
    ) -> np.ndarray:
        """(N, 3) log P(kind), log P(colour words) and log lookalike of each mark (`kappa`, step 2)."""
        kind = referring.kind or "object"
        log_kind = self.log_kind(regions, kind, cache)
        similar = np.zeros(len(regions))
        if kind == "object" and regions:
            similar = lookalike(cache.features(regions), np.exp(log_kind))
        return np.stack([log_kind, colour_log_probability(regions, referring.colours), similar], axis=1)

    def log_kind(self, regions: Sequence[Region], kind: str, cache: _FrameCache) -> np.ndarray:
        """(N,) log P(kind | region): the kind model's, the pose model's for a person, OCR's for a sign."""
        if not regions:
            return np.zeros(0)
        if kind == "person":
            p = inside_fraction(regions, cache.people())
        elif kind == "sign":
            p = np.array([0.9 if r.text else 0.05 for r in regions])
        else:
            probabilities = self.calibration.kind_probabilities(cache.features(regions))
            p = probabilities[:, KIND_COLUMN[kind]]
        return np.log(np.clip(p, 1e-3, 1.0))

    def _landmarks(self, regions: Sequence[Region], landmark: Referring, cache: _FrameCache) -> Landmarks:
        """Candidate boxes for a named landmark: the marks and the frame's further proposals."""
        pool = list(regions)
        for extra in cache.proposals(self._landmark_pool):
            if all(box_iou(extra.box, r.box) <= 0.5 for r in pool):
                pool.append(extra)
        p = self.calibration.noun_phrase(self.noun_phrase_inputs(pool, landmark, cache))
        same = np.array([[box_iou(r.box, b.box) > 0.5 for b in pool] for r in regions], dtype=bool)
        return Landmarks(np.array([b.box for b in pool], float), p, same.reshape(len(regions), len(pool)))


KIND_COLUMN = {kind: column for column, kind in enumerate(KIND_CLASSES)}


class _FrameCache:
    """What one frame's scoring computes once: its regions' features, the pose model's people."""

    def __init__(self, rgb: np.ndarray) -> None:
        self.rgb = rgb
        self._people: list[tuple[float, float, float, float]] | None = None
        self._proposals: list[Region] | None = None
        self._features: dict[tuple[tuple[int, int, int, int], ...], np.ndarray] = {}

    def people(self) -> list[tuple[float, float, float, float]]:
        if self._people is None:
            self._people = person_boxes(self.rgb)
        return self._people

    def proposals(self, max_regions: int) -> list[Region]:
        if self._proposals is None:
            self._proposals = propose_regions(self.rgb, max_regions=max_regions)
        return self._proposals

    def features(self, regions: Sequence[Region]) -> np.ndarray:
        key = tuple(r.box for r in regions)
        if key not in self._features:
            self._features[key] = region_features(self.rgb, regions)
        return self._features[key]


def _landmark_phrases(referring: Referring) -> list[Referring]:
    phrases = (getattr(r, "landmark", None) for r in referring.relations)
    return [p for p in phrases if p is not None]


SCORES_SCHEMA: dict[str, Any] = {
    "type": "object",
    "properties": {
        "scores": {
            "type": "array",
            "items": {
                "type": "object",
                "properties": {"mark": {"type": "integer"}, "score": {"type": "number"}},
                "required": ["mark", "score"],
                "additionalProperties": False,
            },
        }
    },
    "required": ["scores"],
    "additionalProperties": False,
}

SYSTEM_PROMPT = (
    "You ground referring expressions in images. The image shows numbered marks, each on a candidate "
    "object. For every mark, give the probability (0 to 1) that it is something the instruction refers "
    "to. Score each mark on its own: when the words fit several marks equally (two identical cups for "
    "'the cup'), give each of them the same high score; give marks the words do not fit scores near 0. "
    "Be calibrated: of the marks you score 0.8, about eight in ten should be what the words mean. "
    "Answer only with JSON matching the schema."
)


class ChatGrounder:
    """A VLM over an OpenAI-compatible POST {base_url}/chat/completions, structured JSON output."""

    name = "chat"

    def __init__(
        self, base_url: str, model: str, api_key: str | None = None, timeout_s: float = 60.0
    ) -> None:
        self.base_url = base_url.rstrip("/")
        self.model = model
        self._api_key = api_key
        self._timeout_s = timeout_s

    def request_body(self, marked_png: bytes, n_marks: int, instruction: str) -> dict[str, Any]:
        image_url = "data:image/png;base64," + base64.b64encode(marked_png).decode("ascii")
        text = f"Instruction: {instruction!r}. Marks 1 to {n_marks}. Score every mark."
        return {
            "model": self.model,
            "temperature": 0,
            "messages": [
                {"role": "system", "content": SYSTEM_PROMPT},
                {
                    "role": "user",
                    "content": [
                        {"type": "text", "text": text},
                        {"type": "image_url", "image_url": {"url": image_url}},
                    ],
                },
            ],
            "response_format": {
                "type": "json_schema",
                "json_schema": {"name": "mark_scores", "strict": True, "schema": SCORES_SCHEMA},
            },
        }

    def score(self, rgb: np.ndarray, regions: Sequence[Region], instruction: str) -> np.ndarray:
        import httpx

        from .draw import draw_marks, encode_png

        png = encode_png(draw_marks(rgb, [r.box for r in regions]))
        headers = {"Authorization": f"Bearer {self._api_key}"} if self._api_key else {}
        url = f"{self.base_url}/chat/completions"
        try:
            response = httpx.post(
                url,
                json=self.request_body(png, len(regions), instruction),
                headers=headers,
                timeout=self._timeout_s,
            )
        except httpx.HTTPError as exc:
            raise GroundingError(f"chat grounder: cannot reach {url} ({exc})") from None
        if response.status_code != 200:
            raise GroundingError(
                f"chat grounder: {url} answered HTTP {response.status_code}: {response.text[:200]}"
            )
        try:
            answer = response.json()
        except ValueError:
            raise GroundingError(f"chat grounder: {url} answered with a body that is not JSON") from None
        return parse_scores(answer, len(regions))


def parse_scores(answer: Any, n_marks: int) -> np.ndarray:
    """kappa per mark from a chat-completions answer; marks it leaves out get 0."""
    try:
        message = answer["choices"][0]["message"]
    except (KeyError, IndexError, TypeError):
        raise GroundingError("chat grounder: the answer has no choices[0].message") from None
    if message.get("refusal"):
        raise GroundingError(f"chat grounder: the model refused ({message['refusal']})")
    kappa = np.zeros(n_marks)
    try:
        for item in json.loads(message["content"])["scores"]:
            mark = int(item["mark"])
            if 1 <= mark <= n_marks:
                kappa[mark - 1] = float(np.clip(float(item["score"]), 0.0, 1.0))
    except (KeyError, TypeError, ValueError) as exc:
        raise GroundingError(
            f"chat grounder: answer is not {{'scores': [{{'mark', 'score'}}]}} JSON ({exc})"
        ) from None
    return kappa


def ground(
    rgb: np.ndarray,
    instruction: str,
    grounder: Grounder | None = None,
    regions: Sequence[Region] | None = None,
    ocr: bool = True,
    max_regions: int = 20,
) -> Grounding:
    """Propose (unless given), read text (optional), and score every mark against the instruction."""
    if not instruction.strip():
        raise GroundingError("empty instruction")
    grounder = grounder or OfflineGrounder()
    marks = list(regions) if regions is not None else propose_regions(rgb, max_regions=max_regions)
    if ocr:
        marks = attach_text(marks, read_text(rgb), max_regions)
    kappa = grounder.score(rgb, marks, instruction) if marks else np.zeros(0)
    descriptions = grounder.describe(rgb, marks) if isinstance(grounder, OfflineGrounder) else []
    return Grounding(
        instruction, tuple(marks), np.asarray(kappa, dtype=float), tuple(descriptions), grounder.name
    )


def ground_frame(
    rgb: np.ndarray,
    instruction: str,
    grounder: Grounder,
    k: np.ndarray,
    map_T_camera: np.ndarray,
    cell_size: float,
    shape: tuple[int, int],
    ocr: bool = True,
) -> tuple[Grounding, np.ndarray]:
    """Set-of-Marks on a robot's camera frame: its marks scored against the instruction (`ground`)
    and the map cell under each (`mark_cells`), from the pinhole matrix K and T_map_cam."""
    result = ground(rgb, instruction, grounder, ocr=ocr)
    height, width = rgb.shape[:2]
    intrinsics = Intrinsics.from_matrix(k, width, height)
    cells = mark_cells(result.regions, intrinsics, CameraPose.from_matrix(map_T_camera), cell_size, shape)
    return result, cells


def mark_cells(
    regions: Sequence[Region],
    intrinsics: Intrinsics,
    camera_pose: CameraPose,
    cell_size: float,
    shape: tuple[int, int],
) -> np.ndarray:
    """Map cell (flat index, -1 off the map) under each mark: its box's bottom centre on the floor."""
    if not regions:
        return np.zeros(0, dtype=int)
    rays = intrinsics.rays(np.array([r.foot for r in regions]))
    on_floor = camera_pose.floor().intersect(np.zeros(3), rays)
    return cells_of(camera_pose.to_map(on_floor), cell_size, shape)


def kappa_by_cell(cells: np.ndarray, kappa: np.ndarray) -> dict[int, float]:
    """{cell: kappa} for `legs_core.observation.language.kappa_map`; the best mark wins a shared cell."""
    out: dict[int, float] = {}
    for cell, k in zip(cells.tolist(), kappa.tolist(), strict=True):
        if cell >= 0:
            out[cell] = max(out.get(cell, 0.0), float(k))
    return out


def load_models(grounder: Grounder, ocr: bool) -> None:
    """Load what `grounder` needs before the first frame (MiniLM, the calibration, OCR), so a
    server pays for it once, at start-up, and a timing of `ground` is the grounding's alone."""
    if isinstance(grounder, OfflineGrounder):
        grounder.load()
    if ocr:
        read_text(np.zeros((8, 8, 3), np.uint8))


def make_grounder(kind: str, settings: PerceptionSettings, embedder: Embedder | None = None) -> Grounder:
    """'offline', 'chat' (needs a base URL), or 'auto': chat when a base URL is set, else offline
    (which scores its descriptions with `embedder`, MiniLM by default)."""
    if kind == "auto":
        kind = "chat" if settings.vlm_base_url else "offline"
    if kind == "offline":
        return OfflineGrounder(embedder)
    if kind == "chat":
        if not settings.vlm_base_url:
            raise GroundingError("the chat grounder needs a base URL (LEGS_VLM_BASE_URL or --base-url)")
        return ChatGrounder(
            settings.vlm_base_url, settings.vlm_model, settings.vlm_api_key, settings.vlm_timeout_s
        )
    raise GroundingError(f"unknown grounder {kind!r}; expected auto, offline or chat")
