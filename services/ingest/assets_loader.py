"""Loading the asset file: YAML parsing, validation, and errors that say file, line, field and reason."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import yaml
from pydantic import ValidationError

from services.ingest.assets import FILE_TELEMETRY, AssetConfig, AssetsFile, CameraConfig
from shared.geometry.camera import CalibrationFile, Intrinsics, load_calibration

logger = logging.getLogger(__name__)

Loc = Sequence[int | str]


class AssetsFileError(ValueError):
    """An asset file that cannot be used; ``problems`` holds one line per finding."""

    def __init__(self, path: Path, problems: list[str]) -> None:
        self.path = path
        self.problems = problems
        super().__init__(f"{path}: invalid asset file:\n  " + "\n  ".join(problems))


@dataclass(frozen=True)
class LoadedAssets:
    """A validated asset file, with its relative paths resolved and calibrations read."""

    path: Path
    config: AssetsFile
    calibrations: dict[tuple[str, str], CalibrationFile]

    def resolve(self, path: Path) -> Path:
        """A path of the file, relative to the file's folder unless absolute."""
        return path if path.is_absolute() else (self.path.parent / path)

    def asset(self, name: str) -> AssetConfig:
        """The asset of that name (KeyError if none)."""
        for asset in self.config.assets:
            if asset.name == name:
                return asset
        raise KeyError(name)

    def intrinsics(self, asset: str, camera: CameraConfig, width: int, height: int) -> Intrinsics | None:
        """The camera's zoom-1 model for an image of this size: calibration, else its hfov_deg, else None."""
        calibration = self.calibrations.get((asset, camera.name))
        if calibration is not None:
            intrinsics = calibration.intrinsics()
            if (intrinsics.width, intrinsics.height) == (width, height):
                return intrinsics
            scale = width / intrinsics.width
            return Intrinsics(
                width=width,
                height=height,
                fx=intrinsics.fx * scale,
                fy=intrinsics.fy * height / intrinsics.height,
                cx=(intrinsics.cx + 0.5) * scale - 0.5,
                cy=(intrinsics.cy + 0.5) * height / intrinsics.height - 0.5,
                distortion=intrinsics.distortion,
            )
        if camera.hfov_deg is not None:
            return Intrinsics.from_hfov(width, height, camera.hfov_deg)
        return None


def _key_matches(key: yaml.Node, name: str) -> bool:
    return isinstance(key, yaml.ScalarNode) and key.value == name


def _node_at(root: yaml.Node | None, loc: Loc) -> yaml.Node | None:
    """The deepest YAML node along a pydantic error location (discriminator tags are skipped)."""
    node = root
    for part in loc:
        if isinstance(node, yaml.MappingNode):
            found = next((v for k, v in node.value if _key_matches(k, str(part))), None)
            if found is None:
                continue  # a union's tag (the discriminator value), not a key of the file
            node = found
        elif isinstance(node, yaml.SequenceNode) and isinstance(part, int) and 0 <= part < len(node.value):
            node = node.value[part]
        else:
            break
    return node


def _where(path: Path, root: yaml.Node | None, loc: Loc) -> str:
    node = _node_at(root, loc)
    line = f":{node.start_mark.line + 1}" if node is not None else ""
    return f"{path.name}{line}"


def _loc_text(loc: Loc, data: object) -> str:
    """``assets[0](uav1).cameras[1](rgb).source.path``: indices with the names they hold."""
    parts: list[str] = []
    node = data
    for part in loc:
        if isinstance(part, int):
            parts.append(f"[{part}]")
            node = node[part] if isinstance(node, list) and part < len(node) else None
            name = node.get("name") if isinstance(node, dict) else None
            if isinstance(name, str):
                parts.append(f"({name})")
        elif isinstance(node, dict) and part in node:
            parts.append(f".{part}" if parts else part)
            node = node[part]
        elif not (isinstance(node, dict) and node.get("kind") == part):
            parts.append(f".{part}" if parts else part)
            node = None
    return "".join(parts) or "<file>"


def _validation_problems(path: Path, root: yaml.Node | None, data: object, exc: ValidationError) -> list[str]:
    out = []
    for error in exc.errors(include_url=False):
        loc = error["loc"]
        message = error["msg"].removeprefix("Value error, ")
        out.append(f"{_where(path, root, loc)}: {_loc_text(loc, data)}: {message}")
    return out


def _check_files(loaded: LoadedAssets, root: yaml.Node | None, data: object) -> list[str]:
    problems: list[str] = []
    for i, asset in enumerate(loaded.config.assets):
        telemetry = asset.telemetry
        if isinstance(telemetry, FILE_TELEMETRY):
            resolved = loaded.resolve(telemetry.path)
            if not resolved.is_file():
                where: Loc = ("assets", i, "telemetry", "path")
                problems.append(
                    f"{_where(loaded.path, root, where)}: {_loc_text(where, data)}: no such file {resolved}"
                )
        for j, camera in enumerate(asset.cameras):
            if camera.calibration is None:
                continue
            loc: Loc = ("assets", i, "cameras", j, "calibration")
            resolved = loaded.resolve(camera.calibration)
            try:
                loaded.calibrations[(asset.name, camera.name)] = load_calibration(resolved)
            except OSError as exc:
                problems.append(f"{_where(loaded.path, root, loc)}: {_loc_text(loc, data)}: cannot read: {exc}")
            except (ValueError, ValidationError) as exc:
                reason = str(exc).splitlines()[0] if not isinstance(exc, ValidationError) else _first_error(exc)
                problems.append(f"{_where(loaded.path, root, loc)}: {_loc_text(loc, data)}: bad calibration: {reason}")
    return problems


def _first_error(exc: ValidationError) -> str:
    error = exc.errors(include_url=False)[0]
    return f"{'.'.join(str(p) for p in error['loc']) or '<root>'}: {error['msg']}"


def parse_assets(text: str, path: Path) -> LoadedAssets:
    """Validate the text of an asset file located at ``path``; raises :class:`AssetsFileError`."""
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
        data = yaml.safe_load(text)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        where = f"{path.name}:{mark.line + 1}:{mark.column + 1}" if mark is not None else path.name
        raise AssetsFileError(path, [f"{where}: not valid YAML: {exc.problem or exc}"]) from exc
    except yaml.YAMLError as exc:
        raise AssetsFileError(path, [f"{path.name}: not valid YAML: {exc}"]) from exc
    if not isinstance(data, dict):
        raise AssetsFileError(path, [f"{path.name}: the file must be a mapping with an 'assets' list"])
    try:
        config = AssetsFile.model_validate(data)
    except ValidationError as exc:
        raise AssetsFileError(path, _validation_problems(path, root, data, exc)) from exc
    loaded = LoadedAssets(path=path, config=config, calibrations={})
    problems = _check_files(loaded, root, data)
    if problems:
        raise AssetsFileError(path, problems)
    logger.info("asset file %s: %d assets", path, len(config.assets))
    return loaded


def load_assets(path: str | Path) -> LoadedAssets:
    """Read and validate an asset file; raises :class:`AssetsFileError` (also when it cannot be read)."""
    file_path = Path(path)
    try:
        text = file_path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise AssetsFileError(file_path, [f"{file_path}: cannot read: {exc}"]) from exc
    return parse_assets(text, file_path)
