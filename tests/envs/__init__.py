"""Tests of the MuJoCo envs and the success benchmark."""
