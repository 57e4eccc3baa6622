# NOT applied by kustomization.yaml: a reference of every Secret and key the manifests read, with no values.
# Create the real ones from .env (see docs/deployment.md, "Secrets"):
#   kubectl -n inus create secret generic inus-env --from-env-file=.env
#   kubectl -n inus create secret generic inus-mongo-keyfile --from-literal=keyfile="$(openssl rand -base64 756 | tr -d '\n')"
#   kubectl -n inus create secret generic inus-emqx \
#     --from-literal=EMQX_NODE__COOKIE="$(openssl rand -hex 32)" \
#     --from-literal=EMQX_DASHBOARD__DEFAULT_PASSWORD="$(python -c 'import secrets; print(secrets.token_urlsafe(24))')"
#   python -m deploy.k8s.emqx_auth --env-file .env --out build/emqx
#   kubectl -n inus create secret generic inus-emqx-auth --from-file=build/emqx/users.csv --from-file=build/emqx/acl.conf
#   python -m broker.make_cert --out-dir build/tls --name mqtt.example.org
#   kubectl -n inus create secret tls inus-broker-tls --cert=build/tls/server.crt --key=build/tls/server.key
apiVersion: v1
kind: Secret
metadata:
  name: inus-env
type: Opaque
stringData:
  INUS_BROKER_PASSWORD_INGEST: ""
  INUS_BROKER_PASSWORD_DETECTION: ""
  INUS_BROKER_PASSWORD_TRACKING: ""
  INUS_BROKER_PASSWORD_LOCALIZATION: ""
  INUS_BROKER_PASSWORD_USV_FUSION: ""
  INUS_BROKER_PASSWORD_BACKEND: ""
  INUS_BROKER_PASSWORD_EVENTS: ""
  INUS_MONGO_USER: ""
  INUS_MONGO_PASSWORD: ""
  INUS_BACKEND_ADMIN_PASSWORD: ""
  INUS_WHEP_TOKEN: ""
---
apiVersion: v1
kind: Secret
metadata:
  name: inus-mongo-keyfile
type: Opaque
stringData:
  keyfile: ""
---
apiVersion: v1
kind: Secret
metadata:
  name: inus-emqx
type: Opaque
stringData:
  EMQX_NODE__COOKIE: ""
  EMQX_DASHBOARD__DEFAULT_PASSWORD: ""
---
apiVersion: v1
kind: Secret
metadata:
  name: inus-emqx-auth
type: Opaque
stringData:
  users.csv: ""
  acl.conf: ""
---
apiVersion: v1
kind: Secret
metadata:
  name: inus-broker-tls
type: kubernetes.io/tls
stringData:
  tls.crt: ""
  tls.key: ""
