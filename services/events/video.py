"""Video links of cameras: the configured WHEP base URL, else the ``whep_url`` each asset's status gives."""

from __future__ import annotations

from shared.contracts.assets import AssetStatus


class VideoLinks:
    """Knows the cameras of every asset whose status it has seen, and where their live video is."""

    def __init__(self, base_url: str | None) -> None:
        self.base_url = base_url
        self._cameras: dict[str, list[str]] = {}
        self._reported: dict[tuple[str, str], str] = {}

    def learn(self, status: AssetStatus) -> None:
        """Take the cameras (and their reported WHEP URLs) of one asset's newest status."""
        self._cameras[status.asset] = [c.camera for c in status.cameras]
        for key in [k for k in self._reported if k[0] == status.asset]:
            del self._reported[key]
        for camera in status.cameras:
            if camera.whep_url:
                self._reported[(status.asset, camera.camera)] = camera.whep_url

    def url(self, asset: str, camera: str) -> str | None:
        """The live video of one camera: ``{base}/whep/{asset}/{camera}``, else its reported URL, else None."""
        if self.base_url is not None:
            return f"{self.base_url}/whep/{asset}/{camera}"
        return self._reported.get((asset, camera))

    def of_asset(self, asset: str) -> str | None:
        """The live video of an asset's first camera that has one (None: no camera known)."""
        for camera in self._cameras.get(asset, []):
            found = self.url(asset, camera)
            if found is not None:
                return found
        return None
