# The back end: REST API, web workstation and the system of record. A StatefulSet rather than a Deployment so
# that each replica keeps its name (backend-0, backend-1): a restarted pod resumes its persistent MQTT session
# and stores what the broker queued for it; both replicas share the ingest through the "backend" share group,
# and idempotent ids make a message delivered twice (redelivery after a crash) a no-op.
apiVersion: v1
kind: Service
metadata:
  name: backend-headless
  labels:
    app.kubernetes.io/name: backend
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: backend
  ports:
    - name: http
      port: 8080
      targetPort: http
---
# The one Service reachable from outside the cluster (put a TLS-terminating ingress or load balancer before it).
apiVersion: v1
kind: Service
metadata:
  name: backend
  labels:
    app.kubernetes.io/name: backend
spec:
  type: LoadBalancer
  selector:
    app.kubernetes.io/name: backend
  ports:
    - name: http
      port: 80
      targetPort: http
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: backend
  labels:
    app.kubernetes.io/name: backend
spec:
  serviceName: backend-headless
  replicas: 2
  podManagementPolicy: Parallel
  selector:
    matchLabels:
      app.kubernetes.io/name: backend
  template:
    metadata:
      labels:
        app.kubernetes.io/name: backend
    spec:
      enableServiceLinks: false
      automountServiceAccountToken: false
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: backend
          image: inus/backend:0.1.0
          command: ["python", "-m", "services.backend"]
          ports:
            - name: http
              containerPort: 8080
          env:
            - name: MQTT_URL
              valueFrom:
                configMapKeyRef: {name: inus-platform, key: MQTT_URL}
            - name: INUS_MODE
              value: production
            - name: INUS_MQTT_USERNAME
              value: backend
            - name: INUS_MQTT_PASSWORD
              valueFrom:
                secretKeyRef: {name: inus-env, key: INUS_BROKER_PASSWORD_BACKEND}
            # A restart within this long resumes the session; after it the broker hands the queue to the group.
            - name: INUS_MQTT_SESSION_EXPIRY_S
              value: "300"
            - name: INUS_MONGO_USER
              valueFrom:
                secretKeyRef: {name: inus-env, key: INUS_MONGO_USER}
            - name: INUS_MONGO_PASSWORD
              valueFrom:
                secretKeyRef: {name: inus-env, key: INUS_MONGO_PASSWORD}
            - name: MONGO_HOSTS
              valueFrom:
                configMapKeyRef: {name: inus-platform, key: MONGO_HOSTS}
            - name: MONGO_REPLICA_SET
              valueFrom:
                configMapKeyRef: {name: inus-platform, key: MONGO_REPLICA_SET}
            - name: MONGO_URI
              value: mongodb://$(INUS_MONGO_USER):$(INUS_MONGO_PASSWORD)@$(MONGO_HOSTS)/?replicaSet=$(MONGO_REPLICA_SET)&authSource=admin
            - name: INUS_BACKEND_INSTANCE
              valueFrom:
                fieldRef: {fieldPath: metadata.name}
            # The object lifecycle (events, zone presence, alerts) runs in partitions by asset, leased among the
            # replicas; a dead replica's partitions pass to the others with their state (docs/scaling.md).
            # At least the replica count.
            - name: INUS_BACKEND_LIFECYCLE_PARTITIONS
              value: "4"
            - name: INUS_BACKEND_HOST
              value: 0.0.0.0
            - name: INUS_BACKEND_PORT
              value: "8080"
            - name: INUS_BACKEND_TRUST_FORWARDED_FOR
              value: "true"
            - name: INUS_BACKEND_ADMIN_PASSWORD
              valueFrom:
                secretKeyRef: {name: inus-env, key: INUS_BACKEND_ADMIN_PASSWORD}
            # The WHEP proxy (/whep/{asset}/{camera}) calls ingest with this token; ingest reads the same key.
            - name: INUS_BACKEND_WHEP_UPSTREAM_TOKEN
              valueFrom:
                secretKeyRef: {name: inus-env, key: INUS_WHEP_TOKEN}
            # The only servers the proxy and the clip export call: each asset group's ingest.
            - name: INUS_BACKEND_INGEST_ORIGINS
              value: '["http://ingest-air:8889", "http://ingest-mast:8889"]'
            - name: INUS_BACKEND_BASEMAP_DIRS
              value: '["/data/basemaps"]'
          # Ready: database and broker reachable (503 otherwise). Alive: the HTTP server answers at all, so a
          # database outage takes the pod out of the Service without restarting it.
          readinessProbe:
            httpGet:
              path: /health
              port: http
            initialDelaySeconds: 5
            periodSeconds: 10
            timeoutSeconds: 5
          livenessProbe:
            tcpSocket:
              port: http
            initialDelaySeconds: 30
            periodSeconds: 20
            failureThreshold: 3
          resources:
            requests: {cpu: 500m, memory: 512Mi}
            limits: {cpu: "2", memory: 1Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - {name: tmp, mountPath: /tmp}
            - {name: basemaps, mountPath: /data/basemaps, readOnly: true}
      volumes:
        - name: tmp
          emptyDir: {}
        # Offline base layers (MBTiles, PMTiles, GeoTIFF): copy them onto the claim once, like the models.
        - name: basemaps
          persistentVolumeClaim:
            claimName: inus-basemaps
            readOnly: true
---
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: inus-basemaps
  labels:
    app.kubernetes.io/name: backend
spec:
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 20Gi
---
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: backend
  labels:
    app.kubernetes.io/name: backend
spec:
  minAvailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: backend
