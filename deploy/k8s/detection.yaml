# Detection workers: stateless, one frame at a time from the shared subscription $share/detection/... so any
# number of replicas split the frames and none sees a frame twice. Each worker runs one inference thread
# (bench/scale.py measures the scaling); the autoscaler adds workers while they are busy.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: inus-models
  labels:
    app.kubernetes.io/name: inus-models
spec:
  # Read by every detection and usv_fusion pod on any node: a ReadWriteMany class (NFS, CephFS, EFS...).
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 1Gi
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: detection
  labels:
    app.kubernetes.io/name: detection
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: detection
  strategy:
    type: RollingUpdate
    rollingUpdate: {maxSurge: 1, maxUnavailable: 0}
  template:
    metadata:
      labels:
        app.kubernetes.io/name: detection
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
        - name: detection
          image: inus/detection:0.1.0
          command: ["python", "-m", "services.detection"]
          env:
            - name: MQTT_URL
              valueFrom:
                configMapKeyRef: {name: inus-platform, key: MQTT_URL}
            - name: INUS_MODE
              value: production
            - name: INUS_MQTT_USERNAME
              value: detection
            - name: INUS_MQTT_PASSWORD
              valueFrom:
                secretKeyRef: {name: inus-env, key: INUS_BROKER_PASSWORD_DETECTION}
            # A replaced pod's session ends with it, so its share of the group goes to the live workers at once.
            - name: INUS_MQTT_SESSION_EXPIRY_S
              value: "0"
            - name: INUS_DETECTION_INSTANCE
              valueFrom:
                fieldRef: {fieldPath: metadata.name}
            - name: INUS_DETECTION_SHARE_GROUP
              value: detection
            - name: INUS_DETECTION_THREADS
              value: "1"
            - name: OMP_NUM_THREADS
              value: "1"
            - name: INUS_DETECTION_MODELS_DIR
              value: /opt/inus/models
          readinessProbe:
            exec:
              command: ["python", "-m", "services.stack.probe", "detection"]
            initialDelaySeconds: 10
            periodSeconds: 15
            timeoutSeconds: 10
          livenessProbe:
            exec:
              command: ["python", "-m", "services.stack.probe", "detection"]
            initialDelaySeconds: 60
            periodSeconds: 30
            timeoutSeconds: 10
            failureThreshold: 10
          resources:
            requests: {cpu: "1", memory: 512Mi}
            limits: {cpu: "1", memory: 1Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - {name: models, mountPath: /opt/inus/models, readOnly: true}
            - {name: tmp, mountPath: /tmp}
      volumes:
        - name: models
          persistentVolumeClaim:
            claimName: inus-models
            readOnly: true
        - name: tmp
          emptyDir: {}
---
# CPU-based: a worker that keeps its one core busy is falling behind its share of frames. See docs/scaling.md for
# the custom-metric alternative (frames dropped per worker, or the broker's backlog of the share group).
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: detection
  labels:
    app.kubernetes.io/name: detection
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: detection
  minReplicas: 2
  maxReplicas: 16
  metrics:
    - type: Resource
      resource:
        name: cpu
        target:
          type: Utilization
          averageUtilization: 75
  behavior:
    scaleUp:
      stabilizationWindowSeconds: 30
      policies:
        - {type: Pods, value: 4, periodSeconds: 60}
    scaleDown:
      stabilizationWindowSeconds: 300
      policies:
        - {type: Pods, value: 1, periodSeconds: 120}
