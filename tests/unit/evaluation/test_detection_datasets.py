"""Readers of VisDrone, YOLO, COCO and VOC annotations on small files, and their class mapping."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from evaluation.detection.datasets import Sample, load_dataset
from services.detection.classes import IGNORE, ClassMap, normalise_name


def images(folder: Path, names: list[str], size: tuple[int, int] = (100, 200)) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for name in names:
        cv2.imwrite(str(folder / name), np.zeros(size, np.uint8))
    return folder


def rows(sample: Sample) -> list[tuple[float, float, float, float, str, str]]:
    return [(b.x1, b.y1, b.x2, b.y2, b.label, b.source) for b in sample.boxes]


VOC = """<annotation><size><width>200</width><height>100</height><depth>1</depth></size>
<object><name>Person</name><difficult>0</difficult><bndbox><xmin>1</xmin><ymin>2</ymin><xmax>11</xmax><ymax>22</ymax></bndbox></object>
<object><name>Car</name><bndbox><xmin>30</xmin><ymin>30</ymin><xmax>60</xmax><ymax>50</ymax></bndbox></object>
<object><name>OtherVehicle</name><bndbox><xmin>70</xmin><ymin>30</ymin><xmax>90</xmax><ymax>50</ymax></bndbox></object>
<object><name>Bicycle</name><bndbox><xmin>100</xmin><ymin>30</ymin><xmax>110</xmax><ymax>50</ymax></bndbox></object>
<object><name>DontCare</name><bndbox><xmin>120</xmin><ymin>0</ymin><xmax>200</xmax><ymax>100</ymax></bndbox></object>
<object><name>Person</name><difficult>1</difficult><bndbox><xmin>5</xmin><ymin>60</ymin><xmax>9</xmax><ymax>70</ymax></bndbox></object>
</annotation>"""


def test_voc_with_dontcare_difficult_and_unmapped_classes(tmp_path: Path) -> None:
    imgs = images(tmp_path / "images", ["a.jpg", "b.jpg", "c.png"])
    labels = tmp_path / "annotations"
    labels.mkdir()
    (labels / "a.xml").write_text(VOC)
    (tmp_path / "val.txt").write_text("a\nc\n")
    samples = load_dataset(imgs, labels, "voc", split=tmp_path / "val.txt")
    assert [s.image.name for s in samples] == ["a.jpg", "c.png"]
    assert rows(samples[0]) == [
        (1.0, 2.0, 11.0, 22.0, "person", "Person"),
        (30.0, 30.0, 60.0, 50.0, "vehicle", "Car"),
        (70.0, 30.0, 90.0, 50.0, "vehicle", "OtherVehicle"),
        (120.0, 0.0, 200.0, 100.0, IGNORE, "DontCare"),
        (5.0, 60.0, 9.0, 70.0, IGNORE, "Person"),
    ]
    assert len(samples[0].objects) == 3 and len(samples[0].ignores) == 2
    assert samples[1].boxes == ()  # no annotation file: no objects
    mapped = load_dataset(imgs, labels, "voc", class_map={"Bicycle": "vehicle", "Car": None})
    assert [b.source for b in mapped[0].objects] == ["Person", "OtherVehicle", "Bicycle"]


def test_visdrone(tmp_path: Path) -> None:
    imgs = images(tmp_path / "images", ["0001.jpg"])
    labels = tmp_path / "annotations"
    labels.mkdir()
    (labels / "0001.txt").write_text(
        "10,20,30,40,1,1,0,0\n5,5,10,10,1,4,0,1\n50,50,5,5,0,0,0,0\n60,60,5,5,1,3,0,0\n70,70,5,5,0,2,0,0\n1,1,2,2,1,9,0,0\n"
    )
    (sample,) = load_dataset(imgs, labels, "visdrone")
    assert rows(sample) == [
        (10.0, 20.0, 40.0, 60.0, "person", "pedestrian"),
        (5.0, 5.0, 15.0, 15.0, "vehicle", "car"),
        (50.0, 50.0, 55.0, 55.0, IGNORE, "ignored regions"),
        (70.0, 70.0, 75.0, 75.0, IGNORE, "people"),  # score 0: ignored in evaluation
        (1.0, 1.0, 3.0, 3.0, "vehicle", "bus"),
    ]


@pytest.mark.parametrize("style", ["yaml_dict", "yaml_list", "classes_txt"])
def test_yolo_denormalises_with_the_image_size(tmp_path: Path, style: str) -> None:
    imgs = images(tmp_path / "images", ["x.png"], size=(100, 200))
    labels = tmp_path / "labels"
    labels.mkdir()
    (labels / "x.txt").write_text("1 0.5 0.5 0.2 0.4\n0 0.1 0.1 0.1 0.2\n2 0.9 0.9 0.1 0.1\n")
    if style == "yaml_dict":
        (tmp_path / "data.yaml").write_text("names:\n  0: pedestrian\n  1: truck\n  2: tree\n")
    elif style == "yaml_list":
        (tmp_path / "data.yaml").write_text("names: [pedestrian, truck, tree]\n")
    else:
        (labels / "classes.txt").write_text("pedestrian\ntruck\ntree\n")
    (sample,) = load_dataset(imgs, labels, "yolo")
    assert [(b.label, b.source) for b in sample.boxes] == [("vehicle", "truck"), ("person", "pedestrian")]
    assert [(b.x1, b.y1, b.x2, b.y2) for b in sample.boxes] == [
        pytest.approx((80.0, 30.0, 120.0, 70.0)),
        pytest.approx((10.0, 0.0, 30.0, 20.0)),
    ]


def test_yolo_without_names_fails_clearly(tmp_path: Path) -> None:
    imgs = images(tmp_path / "images", ["x.png"])
    (tmp_path / "labels").mkdir()
    with pytest.raises(FileNotFoundError, match=r"classes\.txt"):
        load_dataset(imgs, tmp_path / "labels", "yolo")


def test_coco_with_crowd(tmp_path: Path) -> None:
    imgs = images(tmp_path / "images", ["p.jpg", "q.jpg"])
    data = {
        "images": [{"id": 1, "file_name": "sub/p.jpg"}, {"id": 2, "file_name": "q.jpg"}],
        "categories": [{"id": 1, "name": "person"}, {"id": 3, "name": "car"}, {"id": 18, "name": "dog"}],
        "annotations": [
            {"image_id": 1, "category_id": 1, "bbox": [1, 2, 3, 4]},
            {"image_id": 1, "category_id": 18, "bbox": [5, 5, 5, 5]},
            {"image_id": 2, "category_id": 3, "bbox": [10, 10, 20, 10]},
            {"image_id": 2, "category_id": 1, "bbox": [0, 0, 50, 50], "iscrowd": 1},
        ],
    }
    (tmp_path / "ann").mkdir()
    (tmp_path / "ann" / "instances.json").write_text(json.dumps(data))
    p, q = load_dataset(imgs, tmp_path / "ann", "coco")
    assert rows(p) == [(1.0, 2.0, 4.0, 6.0, "person", "person")]
    assert rows(q) == [(10.0, 10.0, 30.0, 20.0, "vehicle", "car"), (0.0, 0.0, 50.0, 50.0, IGNORE, "person")]


def test_class_map_rules() -> None:
    assert normalise_name("Other Vehicle") == "othervehicle" == normalise_name("other_vehicle")
    mapper = ClassMap({"bicycle": "vehicle"})
    assert (mapper("Bicycle"), mapper("awning-tricycle"), mapper("DontCare"), mapper("tree")) == (
        "vehicle",
        "vehicle",
        IGNORE,
        None,
    )
    with pytest.raises(ValueError, match="not one of"):
        ClassMap({"bicycle": "bike"})
    with pytest.raises(ValueError, match="unknown annotation format"):
        load_dataset(".", ".", "kitti")  # type: ignore[arg-type]
