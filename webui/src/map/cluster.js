// leaflet.markercluster, loaded after the global L exists.

import L from "./leaflet.js";
import "leaflet.markercluster";
import "leaflet.markercluster/dist/MarkerCluster.css";

/** A cluster group whose cluster icons are built from DOM nodes (no HTML strings). */
export function clusterGroup(options = {}) {
  return L.markerClusterGroup({
    showCoverageOnHover: false,
    spiderfyOnMaxZoom: true,
    chunkedLoading: true,
    maxClusterRadius: 40,
    disableClusteringAtZoom: 18,
    iconCreateFunction(cluster) {
      const n = cluster.getChildCount();
      const size = n < 10 ? "small" : n < 100 ? "medium" : "large";
      const node = document.createElement("div");
      const label = document.createElement("span");
      label.textContent = String(n);
      node.append(label);
      return L.divIcon({ html: node, className: `ev-cluster ev-cluster-${size}`, iconSize: L.point(32, 32) });
    },
    ...options,
  });
}
