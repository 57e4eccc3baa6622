# USV fusion pairs the scans of the two USVs of each group, so one instance serves a group (Recreate: never two
# at once). More groups scale out as more Deployments, each with its own INUS_USV_FUSION_GROUPS and instance.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: usv-fusion
  labels:
    app.kubernetes.io/name: usv-fusion
spec:
  replicas: 1
  strategy:
    type: Recreate
  selector:
    matchLabels:
      app.kubernetes.io/name: usv-fusion
  template:
    metadata:
      labels:
        app.kubernetes.io/name: usv-fusion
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
        - name: usv-fusion
          image: inus/usv_fusion:0.1.0
          command: ["python", "-m", "services.usv_fusion"]
          env:
            - name: MQTT_URL
              valueFrom:
                configMapKeyRef: {name: inus-platform, key: MQTT_URL}
            - name: INUS_MODE
              value: production
            - name: INUS_MQTT_USERNAME
              value: usv_fusion
            - name: INUS_MQTT_PASSWORD
              valueFrom:
                secretKeyRef: {name: inus-env, key: INUS_BROKER_PASSWORD_USV_FUSION}
            - name: INUS_USV_FUSION_INSTANCE
              value: harbour
            - name: INUS_USV_FUSION_GROUPS
              value: '{"harbour": ["usv_a", "usv_b"]}'
            - name: INUS_USV_FUSION_MODEL_PATH
              value: /opt/inus/models/usv_fusion/mgnn_danet.onnx
            - name: INUS_USV_FUSION_THREADS
              value: "1"
            - name: OMP_NUM_THREADS
              value: "1"
          readinessProbe:
            exec:
              command: ["python", "-m", "services.stack.probe", "usv_fusion"]
            initialDelaySeconds: 10
            periodSeconds: 15
            timeoutSeconds: 10
          livenessProbe:
            exec:
              command: ["python", "-m", "services.stack.probe", "usv_fusion"]
            initialDelaySeconds: 60
            periodSeconds: 30
            timeoutSeconds: 10
            failureThreshold: 10
          resources:
            requests: {cpu: "1", memory: 1Gi}
            limits: {cpu: "2", memory: 2Gi}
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
