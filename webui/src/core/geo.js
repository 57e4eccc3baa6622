// Flat-earth local geometry for display: offsets, camera footprints, ellipses and oriented boxes.
//
// Every shape here is drawn on a map a few kilometres across at most, so a local tangent plane at the
// reference point (north/east metres scaled by the WGS84 radii of curvature) is accurate to well under
// a pixel. Rotations follow shared/geometry/rotation.py: Z-Y-X yaw/pitch/roll, camera axes OpenCV.

const A = 6378137.0;
const E2 = 6.69437999014e-3;
const DEG = Math.PI / 180;

/** Metres per degree of latitude and of longitude at latitude `lat` (WGS84). */
export function metresPerDegree(lat) {
  const s = Math.sin(lat * DEG);
  const w = Math.sqrt(1 - E2 * s * s);
  const meridian = (A * (1 - E2)) / (w * w * w);
  const normal = A / w;
  return { lat: meridian * DEG, lon: normal * Math.cos(lat * DEG) * DEG };
}

/** The point `north`, `east` metres away from (lat, lon). */
export function offset(lat, lon, north, east) {
  const m = metresPerDegree(lat);
  return [lat + north / m.lat, lon + east / m.lon];
}

/** North and east metres from (lat0, lon0) to (lat, lon). */
export function toLocal(lat0, lon0, lat, lon) {
  const m = metresPerDegree(lat0);
  return { north: (lat - lat0) * m.lat, east: (lon - lon0) * m.lon };
}

function rz(a) {
  const c = Math.cos(a), s = Math.sin(a);
  return [[c, -s, 0], [s, c, 0], [0, 0, 1]];
}
function ry(a) {
  const c = Math.cos(a), s = Math.sin(a);
  return [[c, 0, s], [0, 1, 0], [-s, 0, c]];
}
function rx(a) {
  const c = Math.cos(a), s = Math.sin(a);
  return [[1, 0, 0], [0, c, -s], [0, s, c]];
}
function mul(a, b) {
  const out = [[0, 0, 0], [0, 0, 0], [0, 0, 0]];
  for (let i = 0; i < 3; i++) for (let j = 0; j < 3; j++) for (let k = 0; k < 3; k++) out[i][j] += a[i][k] * b[k][j];
  return out;
}
function apply(m, v) {
  return [0, 1, 2].map((i) => m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2]);
}

/** Rz(yaw) Ry(pitch) Rx(roll), angles in degrees. */
export function eulerZyx(yaw, pitch, roll) {
  return mul(mul(rz(yaw * DEG), ry(pitch * DEG)), rx(roll * DEG));
}

const CAMERA_TO_GIMBAL = [[0, 0, 1], [1, 0, 0], [0, 1, 0]];

/** Camera (OpenCV axes) to NED from a contract Pose: gimbal angles in the platform or earth frame. */
export function cameraToNed(pose) {
  const p = pose.platform || { yaw_deg: 0, pitch_deg: 0, roll_deg: 0 };
  const g = pose.gimbal || { yaw_deg: 0, pitch_deg: 0, roll_deg: 0, frame: "platform" };
  const ref = g.frame === "earth" ? eulerZyx(0, 0, 0) : eulerZyx(p.yaw_deg, p.pitch_deg, p.roll_deg);
  return mul(mul(ref, eulerZyx(g.yaw_deg, g.pitch_deg, g.roll_deg)), CAMERA_TO_GIMBAL);
}

/**
 * Whether a pose says where its camera looks: a gimbal in the platform frame (or no gimbal) needs the
 * platform attitude, which telemetry may report as unknown; an earth-referenced gimbal does not.
 */
export function poseIsPlaceable(pose) {
  if (!pose || !pose.position) return false;
  if (pose.gimbal && pose.gimbal.frame === "earth") return true;
  return Boolean(pose.platform);
}

/**
 * The ground footprint to draw for a camera: the sensor's own corners when its telemetry reports them
 * (MISB ST 0601 corners, [{lat, lon}] x4: upper left, upper right, lower right, lower left), else the one
 * computed from the pose; `source` says which. Null when neither can be had.
 */
export function cameraFootprint(pose, reportedCorners, hfovDeg, vfovDeg, heightM, maxRangeM = 5000) {
  if (Array.isArray(reportedCorners) && reportedCorners.length === 4) {
    return { corners: reportedCorners.map((c) => [c.lat, c.lon]), source: "reported" };
  }
  if (!poseIsPlaceable(pose)) return null;
  const corners = footprint(pose, hfovDeg, vfovDeg, heightM, maxRangeM);
  return corners ? { corners, source: "computed" } : null;
}

/** Vertical FOV from the horizontal one and the image aspect (pinhole). */
export function verticalFov(hfovDeg, width, height) {
  return (2 * Math.atan(Math.tan((hfovDeg * DEG) / 2) * (height / width))) / DEG;
}

/**
 * Ground footprint of a camera: the four image corners ray-cast to a flat ground `heightM` below it.
 * A corner ray that points above the horizon (or meets the ground beyond `maxRangeM`) is cut at
 * `maxRangeM` horizontally, so a camera looking at the horizon still gets a bounded shape.
 * Returns [[lat, lon] x4] (top-left, top-right, bottom-right, bottom-left) or null when below ground.
 */
export function footprint(pose, hfovDeg, vfovDeg, heightM, maxRangeM = 5000) {
  if (!(heightM > 0.5) || !(hfovDeg > 0) || !(vfovDeg > 0)) return null;
  const r = cameraToNed(pose);
  const tx = Math.tan((hfovDeg * DEG) / 2);
  const ty = Math.tan((vfovDeg * DEG) / 2);
  const corners = [[-tx, -ty], [tx, -ty], [tx, ty], [-tx, ty]];
  const { lat, lon } = pose.position;
  return corners.map(([x, y]) => {
    const [n, e, d] = apply(r, [x, y, 1]);
    const horiz = Math.hypot(n, e);
    let scale = d > 1e-9 ? heightM / d : Infinity;
    if (horiz * scale > maxRangeM || !Number.isFinite(scale)) scale = horiz > 1e-9 ? maxRangeM / horiz : 0;
    return offset(lat, lon, n * scale, e * scale);
  });
}

/** Height of the camera above the ground it looks at (m): from home altitude, or a configured ground. */
export function heightAboveGround(position, homeAltM, groundAltM) {
  if (position.alt_ref === "home") return position.alt_m;
  const ground = typeof homeAltM === "number" ? homeAltM : groundAltM;
  return position.alt_m - ground;
}

/** Polygon [[lat, lon]...] of an ellipse with semi-axes (m), major axis at `azimuthDeg` from north. */
export function ellipse(lat, lon, majorM, minorM, azimuthDeg, n = 36) {
  const az = azimuthDeg * DEG;
  const pts = [];
  for (let i = 0; i < n; i++) {
    const t = (2 * Math.PI * i) / n;
    const a = majorM * Math.cos(t);
    const b = minorM * Math.sin(t);
    // major axis along azimuth (north = 0, clockwise), minor axis 90 degrees clockwise from it
    const north = a * Math.cos(az) - b * Math.sin(az);
    const east = a * Math.sin(az) + b * Math.cos(az);
    pts.push(offset(lat, lon, north, east));
  }
  return pts;
}

/** Corners [[lat, lon] x4] of a box `lengthM` long along `headingDeg` and `widthM` across it. */
export function orientedRectangle(lat, lon, lengthM, widthM, headingDeg) {
  const h = (headingDeg || 0) * DEG;
  const fwd = [Math.cos(h), Math.sin(h)];
  const right = [-Math.sin(h), Math.cos(h)];
  const l = lengthM / 2, w = widthM / 2;
  return [[l, -w], [l, w], [-l, w], [-l, -w]].map(([f, r]) =>
    offset(lat, lon, f * fwd[0] + r * right[0], f * fwd[1] + r * right[1]),
  );
}

/** Initial bearing (deg from north) from point a to point b, flat-earth. */
export function bearing(a, b) {
  const d = toLocal(a[0], a[1], b[0], b[1]);
  return (Math.atan2(d.east, d.north) / DEG + 360) % 360;
}
