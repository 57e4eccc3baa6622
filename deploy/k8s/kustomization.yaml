# INUS on Kubernetes: `kubectl apply -k deploy/k8s` (see docs/deployment.md). Secrets are not listed here:
# create them from .env first (secrets.template.yaml names every key); applying a template would blank them.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: inus
labels:
  - pairs:
      app.kubernetes.io/part-of: inus
resources:
  - namespace.yaml
  - config.yaml
  - mongo.yaml
  - emqx.yaml
  - backend.yaml
  - detection.yaml
  - localization.yaml
  - tracking.yaml
  - ingest.yaml
  - usv_fusion.yaml
  - events.yaml
  - networkpolicy.yaml
# Point the platform's images at your registry and release in one place.
images:
  - name: inus/backend
    newTag: "0.1.0"
  - name: inus/detection
    newTag: "0.1.0"
  - name: inus/localization
    newTag: "0.1.0"
  - name: inus/tracking
    newTag: "0.1.0"
  - name: inus/ingest
    newTag: "0.1.0"
  - name: inus/usv_fusion
    newTag: "0.1.0"
  - name: inus/events
    newTag: "0.1.0"
