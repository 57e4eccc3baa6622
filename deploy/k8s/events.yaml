# The Cursor-on-Target bridge: object events, tracks, USV obstacles and the assets sent to a TAK server
# (docs/events.md). Not a shared subscription: each instance feeds one TAK endpoint, so one replica per endpoint
# (Recreate: never two at once). It accepts no connections; it sends to TAK_URL of ConfigMap inus-platform.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: events
  labels:
    app.kubernetes.io/name: events
spec:
  replicas: 1
  strategy:
    type: Recreate
  selector:
    matchLabels:
      app.kubernetes.io/name: events
  template:
    metadata:
      labels:
        app.kubernetes.io/name: events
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
        - name: events
          image: inus/events:0.1.0
          command: ["python", "-m", "services.events"]
          env:
            - name: MQTT_URL
              valueFrom:
                configMapKeyRef: {name: inus-platform, key: MQTT_URL}
            - name: INUS_MODE
              value: production
            - name: INUS_MQTT_USERNAME
              value: events
            - name: INUS_MQTT_PASSWORD
              valueFrom:
                secretKeyRef: {name: inus-env, key: INUS_BROKER_PASSWORD_EVENTS}
            - name: INUS_EVENTS_TAK_URL
              valueFrom:
                configMapKeyRef: {name: inus-platform, key: TAK_URL}
            - name: INUS_EVENTS_VIDEO_BASE_URL
              value: ""
            - name: INUS_EVENTS_MIN_INTERVAL_S
              value: "1"
          readinessProbe:
            exec:
              command: ["python", "-m", "services.stack.probe", "events"]
            initialDelaySeconds: 5
            periodSeconds: 15
            timeoutSeconds: 10
          livenessProbe:
            exec:
              command: ["python", "-m", "services.stack.probe", "events"]
            initialDelaySeconds: 30
            periodSeconds: 30
            timeoutSeconds: 10
            failureThreshold: 10
          resources:
            requests: {cpu: 100m, memory: 128Mi}
            limits: {cpu: 500m, memory: 256Mi}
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
