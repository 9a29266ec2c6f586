"""INPUT: folders (recursive), globs, list files, image paths; what names nothing is a usage error."""

import os

import pytest

from visionfit.batch.inputs import expand_inputs
from visionfit.errors import ParameterError


@pytest.fixture
def tree(tmp_path):
    for rel in ("a/1.png", "a/2.JPG", "a/sub/3.tif", "a/.hidden/4.png", "a/notes.txt", "b/5.png"):
        path = tmp_path / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(b"x")
    return tmp_path


def names(paths, root):
    return [os.path.relpath(p, root) for p in paths]


def test_a_folder_is_searched_recursively_for_image_extensions(tree):
    assert names(expand_inputs(str(tree / "a")), tree) == ["a/1.png", "a/2.JPG", "a/sub/3.tif"]


def test_a_glob_takes_its_matches_and_repeats_are_dropped(tree):
    found = expand_inputs([str(tree / "**" / "*.png"), str(tree / "b" / "5.png")])
    assert names(found, tree) == ["a/1.png", "b/5.png"]


def test_a_list_file_names_paths_relative_to_itself(tree):
    (tree / "list.txt").write_text("# plates\nb/5.png\n\na/1.png\nmissing.png\n")
    assert names(expand_inputs(str(tree / "list.txt")), tree) == ["b/5.png", "a/1.png", "missing.png"]


@pytest.mark.parametrize("item, message", [("nothing_here", "no such file"), ("*.nothing", "matches no file"),
                                           ("empty_dir", "no images"), ("empty.txt", "no paths"),
                                           ("", "an empty input"), ("  ", "an empty input")])   # "" was "."
def test_an_input_that_names_nothing_is_a_usage_error(tree, monkeypatch, item, message):
    monkeypatch.chdir(tree)
    (tree / "empty_dir").mkdir()
    (tree / "empty.txt").write_text("# nothing\n")
    with pytest.raises(ParameterError, match=message):
        expand_inputs(item)
