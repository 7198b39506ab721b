"""Learned policies: the permutation-invariant features extractor (``extractor``) and one VecEnv
over several team sizes (``mixed``). Importing this needs the train extra (torch, SB3)."""
