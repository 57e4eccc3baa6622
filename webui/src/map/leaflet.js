// Leaflet and its marker-cluster plugin, from npm (bundled; never a CDN). The plugin expects a global L.

import L from "leaflet";
import "leaflet/dist/leaflet.css";

window.L = L;
export default L;
