# Tracking is stateful per camera (each tracker holds its camera's recent frames), so it is partitioned, not
# shared: pod tracking-N serves the cameras whose CRC-32 of "asset/camera" modulo INUS_TRACKING_PARTITIONS is N
# (services/tracking/config.py). The partition is the pod's ordinal, from the label the StatefulSet controller
# puts on each pod (apps.kubernetes.io/pod-index, Kubernetes 1.28+). INUS_TRACKING_PARTITIONS must equal
# replicas: scale both together (docs/scaling.md).
apiVersion: v1
kind: Service
metadata:
  name: tracking
  labels:
    app.kubernetes.io/name: tracking
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: tracking
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: tracking
  labels:
    app.kubernetes.io/name: tracking
spec:
  serviceName: tracking
  replicas: 2
  podManagementPolicy: Parallel
  selector:
    matchLabels:
      app.kubernetes.io/name: tracking
  template:
    metadata:
      labels:
        app.kubernetes.io/name: tracking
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
        - name: tracking
          image: inus/tracking:0.1.0
          command: ["python", "-m", "services.tracking"]
          env:
            - name: MQTT_URL
              valueFrom:
                configMapKeyRef: {name: inus-platform, key: MQTT_URL}
            - name: INUS_MODE
              value: production
            - name: INUS_MQTT_USERNAME
              value: tracking
            - name: INUS_MQTT_PASSWORD
              valueFrom:
                secretKeyRef: {name: inus-env, key: INUS_BROKER_PASSWORD_TRACKING}
            - name: INUS_TRACKING_INSTANCE
              valueFrom:
                fieldRef: {fieldPath: metadata.name}
            - name: INUS_TRACKING_PARTITIONS
              value: "2"
            - name: INUS_TRACKING_PARTITION
              valueFrom:
                fieldRef: {fieldPath: "metadata.labels['apps.kubernetes.io/pod-index']"}
          readinessProbe:
            exec:
              command: ["python", "-m", "services.stack.probe", "tracking"]
            initialDelaySeconds: 10
            periodSeconds: 15
            timeoutSeconds: 10
          livenessProbe:
            exec:
              command: ["python", "-m", "services.stack.probe", "tracking"]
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
            - {name: tmp, mountPath: /tmp}
      volumes:
        - name: tmp
          emptyDir: {}
