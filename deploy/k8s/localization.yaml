# Localization workers: detections and track updates from the shared group $share/localization/...; the EMQX
# cluster dispatches that group by topic (emqx.yaml), so one camera's boxes stay on one worker and its track
# filters see every fix. Calibration files come from ConfigMap inus-calibration.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: localization
  labels:
    app.kubernetes.io/name: localization
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: localization
  strategy:
    type: RollingUpdate
    rollingUpdate: {maxSurge: 1, maxUnavailable: 0}
  template:
    metadata:
      labels:
        app.kubernetes.io/name: localization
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
        - name: localization
          image: inus/localization:0.1.0
          command: ["python", "-m", "services.localization"]
          env:
            - name: MQTT_URL
              valueFrom:
                configMapKeyRef: {name: inus-platform, key: MQTT_URL}
            - name: INUS_MODE
              value: production
            - name: INUS_MQTT_USERNAME
              value: localization
            - name: INUS_MQTT_PASSWORD
              valueFrom:
                secretKeyRef: {name: inus-env, key: INUS_BROKER_PASSWORD_LOCALIZATION}
            - name: INUS_MQTT_SESSION_EXPIRY_S
              value: "0"
            - name: INUS_LOCALIZATION_INSTANCE
              valueFrom:
                fieldRef: {fieldPath: metadata.name}
            - name: INUS_LOCALIZATION_SHARE_GROUP
              value: localization
            - name: INUS_LOCALIZATION_DETECTIONS_FROM
              value: tracked
            - name: INUS_LOCALIZATION_CALIBRATIONS_DIR
              value: /etc/inus/calibration
          readinessProbe:
            exec:
              command: ["python", "-m", "services.stack.probe", "localization"]
            initialDelaySeconds: 10
            periodSeconds: 15
            timeoutSeconds: 10
          livenessProbe:
            exec:
              command: ["python", "-m", "services.stack.probe", "localization"]
            initialDelaySeconds: 60
            periodSeconds: 30
            timeoutSeconds: 10
            failureThreshold: 10
          resources:
            requests: {cpu: 250m, memory: 256Mi}
            limits: {cpu: "1", memory: 512Mi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - {name: calibration, mountPath: /etc/inus/calibration, readOnly: true}
            - {name: tmp, mountPath: /tmp}
      volumes:
        - name: calibration
          configMap:
            name: inus-calibration
        - name: tmp
          emptyDir: {}
