"""The same batch on a Dask LocalCluster (two worker processes): same results, a lost worker loses nothing."""

import os
import signal

import numpy as np
import pytest

from visionfit.batch import detect_many, iter_results, run
from visionfit.detection import detect
from visionfit.errors import ImageError

from .conftest import comparable, read_lines

pytest.importorskip("distributed")


def test_a_dask_run_gives_the_serial_results(image_folder, serial_records, dask_client, tmp_path):
    report = run(str(image_folder), tmp_path, client=dask_client)
    assert (report.processed, report.failed) == (len(serial_records), 3)
    assert comparable(read_lines(tmp_path)) == serial_records


def test_a_worker_killed_mid_run_loses_nothing(image_folder, serial_records, dask_client, tmp_path):
    pids = dask_client.run(os.getpid)
    seen = []
    for record in iter_results(str(image_folder), tmp_path, client=dask_client):
        seen.append(record["image"])
        if len(seen) == 3:
            os.kill(next(iter(pids.values())), signal.SIGKILL)
    dask_client.wait_for_workers(2, timeout=60)
    assert sorted(seen) == sorted(serial_records), "every image once, none lost, none twice"
    assert comparable(read_lines(tmp_path)) == serial_records


def test_detect_many_on_the_cluster_and_in_processes(image_folder, dask_client):
    from visionfit.io.images import read_image

    path = str(image_folder / "plate_a" / "scene_001.png")
    image = read_image(path)
    expected = [d.ellipse.center for d in detect(image)]
    for options in ({"client": dask_client}, {"jobs": 2}, {"jobs": 1}):
        results = dict(detect_many([image, path, str(image_folder / "empty.png")], **options))
        assert [d.ellipse.center for d in results[0]] == expected
        assert [d.ellipse.center for d in results[path]] == expected
        assert isinstance(results[str(image_folder / "empty.png")], ImageError)


def test_detect_many_takes_a_stream_of_arrays():
    blank = (np.zeros((30, 40), dtype=np.uint8) for _ in range(5))
    assert sorted(detect_many(blank, jobs=1)) == [(i, []) for i in range(5)]


def test_the_command_runs_on_a_scheduler_address_and_on_a_local_cluster(image_folder, dask_client, tmp_path,
                                                                         capsys):
    from .test_command import parse_and_run

    plate = str(image_folder / "plate_a")
    address = dask_client.scheduler.address
    assert parse_and_run([plate, "-o", str(tmp_path / "remote"), "--dask", address, "-q"]) == 0
    assert parse_and_run([plate, "-o", str(tmp_path / "local"), "--dask", "local", "-j", "1", "-q"]) == 0
    assert comparable(read_lines(tmp_path / "remote")) == comparable(read_lines(tmp_path / "local"))
    assert len(read_lines(tmp_path / "local")) == 23


def test_an_unreachable_scheduler_is_an_error_in_one_line(tmp_path, image_folder, capsys, monkeypatch):
    from visionfit.batch import command

    from .test_command import parse_and_run

    monkeypatch.setattr(command, "DASK_CONNECT_SECONDS", 1)

    status = parse_and_run([str(image_folder / "plate_a"), "-o", str(tmp_path), "--dask", "tcp://127.0.0.1:9"])
    assert status == 1
    assert "cannot reach the Dask scheduler at tcp://127.0.0.1:9" in capsys.readouterr().err


def test_images_travel_in_few_tasks_to_workers_that_do_not_profile(image_folder, serial_records, dask_client,
                                                                  tmp_path):
    from distributed import get_task_stream

    with get_task_stream(client=dask_client) as stream:
        run(str(image_folder), tmp_path, client=dask_client)
    assert comparable(read_lines(tmp_path)) == serial_records
    assert len(stream.data) < len(serial_records) / 2, "each task costs milliseconds: several images in one"
    profiling = dask_client.run(lambda dask_worker: "profile" in dask_worker.periodic_callbacks)
    assert not any(profiling.values()), "local_client's workers do not sample their stacks every 10 ms"
