# Ingest: one Deployment per asset group, each serving the assets of its own file in ConfigMap inus-assets
# (an asset must be served by exactly one ingest, so each runs one replica and is replaced with Recreate, never
# side by side). Add a group: a key in inus-assets and a copy of one block below with its name.
---
apiVersion: v1
kind: Service
metadata:
  name: ingest-air
  labels:
    app.kubernetes.io/name: ingest
    inus.io/asset-group: air
spec:
  selector:
    app.kubernetes.io/name: ingest
    inus.io/asset-group: air
  ports:
    - name: whep
      port: 8889
      targetPort: whep
---
# Asset group air: uav1 (MAVLink over UDP 14550, RTSP video)
apiVersion: apps/v1
kind: Deployment
metadata:
  name: ingest-air
  labels:
    app.kubernetes.io/name: ingest
    inus.io/asset-group: air
spec:
  replicas: 1
  strategy:
    type: Recreate
  selector:
    matchLabels:
      app.kubernetes.io/name: ingest
      inus.io/asset-group: air
  template:
    metadata:
      labels:
        app.kubernetes.io/name: ingest
        inus.io/asset-group: air
    spec:
      enableServiceLinks: false
      automountServiceAccountToken: false
      terminationGracePeriodSeconds: 15
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: ingest
          image: inus/ingest:0.1.0
          command: ["python", "-m", "services.ingest"]
          ports:
            - {name: whep, containerPort: 8889}
            - {name: mavlink, containerPort: 14550, protocol: UDP}
          env:
            - name: MQTT_URL
              valueFrom:
                configMapKeyRef: {name: inus-platform, key: MQTT_URL}
            - name: INUS_MODE
              value: production
            - name: INUS_MQTT_USERNAME
              value: ingest
            - name: INUS_MQTT_PASSWORD
              valueFrom:
                secretKeyRef: {name: inus-env, key: INUS_BROKER_PASSWORD_INGEST}
            - name: INUS_INGEST_INSTANCE
              value: air
            - name: INUS_INGEST_ASSETS_FILE
              value: /etc/inus/assets/air.yaml
            - name: INUS_INGEST_WHEP_HOST
              value: 0.0.0.0
            - name: INUS_INGEST_WHEP_PORT
              value: "8889"
            # Where the back end's WHEP proxy reaches this group (its Service), given in each camera's status.
            - name: INUS_INGEST_WHEP_PUBLIC_URL
              value: http://ingest-air:8889
            - name: INUS_INGEST_WHEP_TOKEN
              valueFrom:
                secretKeyRef: {name: inus-env, key: INUS_WHEP_TOKEN}
            # The cameras' recorded segments (docs/recording.md), on the group's own volume; the back end fetches
            # them through this group's Service (port whep), so no volume is shared between pods.
            - name: INUS_INGEST_RECORDINGS_DIR
              value: /data/recordings
          readinessProbe:
            exec:
              command: ["python", "-m", "services.stack.probe", "ingest"]
            initialDelaySeconds: 10
            periodSeconds: 15
            timeoutSeconds: 10
          livenessProbe:
            exec:
              command: ["python", "-m", "services.stack.probe", "ingest"]
            initialDelaySeconds: 60
            periodSeconds: 30
            timeoutSeconds: 10
            failureThreshold: 10
          resources:
            requests: {cpu: "1", memory: 512Mi}
            limits: {cpu: "2", memory: 1Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - {name: assets, mountPath: /etc/inus/assets, readOnly: true}
            - {name: tmp, mountPath: /tmp}
            - {name: recordings, mountPath: /data/recordings}
      volumes:
        # The asset files and, under calibration/, the calibration files they name by relative path.
        - name: assets
          projected:
            sources:
              - configMap:
                  name: inus-assets
                  items:
                    - {key: air.yaml, path: air.yaml}
              - configMap:
                  name: inus-calibration
                  items:
                    - {key: mast1-thermal.json, path: calibration/mast1-thermal.json}
        - name: tmp
          emptyDir: {}
        - name: recordings
          persistentVolumeClaim:
            claimName: ingest-air-recordings
---
apiVersion: v1
kind: Service
metadata:
  name: ingest-mast
  labels:
    app.kubernetes.io/name: ingest
    inus.io/asset-group: mast
spec:
  selector:
    app.kubernetes.io/name: ingest
    inus.io/asset-group: mast
  ports:
    - name: whep
      port: 8889
      targetPort: whep
---
# Asset group mast: mast1 (fixed thermal camera, RTSP)
apiVersion: apps/v1
kind: Deployment
metadata:
  name: ingest-mast
  labels:
    app.kubernetes.io/name: ingest
    inus.io/asset-group: mast
spec:
  replicas: 1
  strategy:
    type: Recreate
  selector:
    matchLabels:
      app.kubernetes.io/name: ingest
      inus.io/asset-group: mast
  template:
    metadata:
      labels:
        app.kubernetes.io/name: ingest
        inus.io/asset-group: mast
    spec:
      enableServiceLinks: false
      automountServiceAccountToken: false
      terminationGracePeriodSeconds: 15
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: ingest
          image: inus/ingest:0.1.0
          command: ["python", "-m", "services.ingest"]
          ports:
            - {name: whep, containerPort: 8889}
          env:
            - name: MQTT_URL
              valueFrom:
                configMapKeyRef: {name: inus-platform, key: MQTT_URL}
            - name: INUS_MODE
              value: production
            - name: INUS_MQTT_USERNAME
              value: ingest
            - name: INUS_MQTT_PASSWORD
              valueFrom:
                secretKeyRef: {name: inus-env, key: INUS_BROKER_PASSWORD_INGEST}
            - name: INUS_INGEST_INSTANCE
              value: mast
            - name: INUS_INGEST_ASSETS_FILE
              value: /etc/inus/assets/mast.yaml
            - name: INUS_INGEST_WHEP_HOST
              value: 0.0.0.0
            - name: INUS_INGEST_WHEP_PORT
              value: "8889"
            # Where the back end's WHEP proxy reaches this group (its Service), given in each camera's status.
            - name: INUS_INGEST_WHEP_PUBLIC_URL
              value: http://ingest-mast:8889
            - name: INUS_INGEST_WHEP_TOKEN
              valueFrom:
                secretKeyRef: {name: inus-env, key: INUS_WHEP_TOKEN}
            # The cameras' recorded segments (docs/recording.md), on the group's own volume; the back end fetches
            # them through this group's Service (port whep), so no volume is shared between pods.
            - name: INUS_INGEST_RECORDINGS_DIR
              value: /data/recordings
          readinessProbe:
            exec:
              command: ["python", "-m", "services.stack.probe", "ingest"]
            initialDelaySeconds: 10
            periodSeconds: 15
            timeoutSeconds: 10
          livenessProbe:
            exec:
              command: ["python", "-m", "services.stack.probe", "ingest"]
            initialDelaySeconds: 60
            periodSeconds: 30
            timeoutSeconds: 10
            failureThreshold: 10
          resources:
            requests: {cpu: "1", memory: 512Mi}
            limits: {cpu: "2", memory: 1Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - {name: assets, mountPath: /etc/inus/assets, readOnly: true}
            - {name: tmp, mountPath: /tmp}
            - {name: recordings, mountPath: /data/recordings}
      volumes:
        # The asset files and, under calibration/, the calibration files they name by relative path.
        - name: assets
          projected:
            sources:
              - configMap:
                  name: inus-assets
                  items:
                    - {key: mast.yaml, path: mast.yaml}
              - configMap:
                  name: inus-calibration
                  items:
                    - {key: mast1-thermal.json, path: calibration/mast1-thermal.json}
        - name: tmp
          emptyDir: {}
        - name: recordings
          persistentVolumeClaim:
            claimName: ingest-mast-recordings
---
# The recorded segments of group air: retention keeps each camera within its disk share of this volume.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: ingest-air-recordings
  labels:
    app.kubernetes.io/name: ingest
    inus.io/asset-group: air
spec:
  accessModes: [ReadWriteOnce]
  resources:
    requests:
      storage: 200Gi
---
# The recorded segments of group mast: retention keeps each camera within its disk share of this volume.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: ingest-mast-recordings
  labels:
    app.kubernetes.io/name: ingest
    inus.io/asset-group: mast
spec:
  accessModes: [ReadWriteOnce]
  resources:
    requests:
      storage: 200Gi
