"""Perception: raw sensor data to LEGS observations (docs/architecture.md, 'How data flows').

- pose.py: MediaPipe skeletons -> the pointing arm, its four vectors and the gesture cone (Eq. 6).
- grounding.py, regions.py: Set-of-Marks grounding -> kappa per mark and per map cell (Eq. 5).
- embeddings.py: `similarity(utterance, descriptions)`, the kappa of Eq. 5 from sentence embeddings.
- speech.py: speech to text with faster-whisper.

Heavy libraries (mediapipe, OpenCV, torch, faster-whisper, rapidocr) are imported inside the
functions that need them, and each model is loaded once per process.
"""
