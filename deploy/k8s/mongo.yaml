# MongoDB as a 3-member replica set: a StatefulSet (official mongo:7 image) behind a headless Service, and a Job
# that runs rs.initiate once (it does nothing when the set exists). Members authenticate to each other with the
# key file in Secret inus-mongo-keyfile; clients with the root account from Secret inus-env. The MongoDB
# Community Operator is the alternative (docs/deployment.md compares them).
apiVersion: v1
kind: Service
metadata:
  name: mongo
  labels:
    app.kubernetes.io/name: mongo
spec:
  clusterIP: None
  publishNotReadyAddresses: true
  selector:
    app.kubernetes.io/name: mongo
  ports:
    - name: mongodb
      port: 27017
      targetPort: mongodb
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: mongo
  labels:
    app.kubernetes.io/name: mongo
spec:
  serviceName: mongo
  replicas: 3
  podManagementPolicy: Parallel
  selector:
    matchLabels:
      app.kubernetes.io/name: mongo
  template:
    metadata:
      labels:
        app.kubernetes.io/name: mongo
    spec:
      enableServiceLinks: false
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 999
        runAsGroup: 999
        fsGroup: 999
        seccompProfile:
          type: RuntimeDefault
      affinity:
        podAntiAffinity:
          preferredDuringSchedulingIgnoredDuringExecution:
            - weight: 100
              podAffinityTerm:
                topologyKey: kubernetes.io/hostname
                labelSelector:
                  matchLabels:
                    app.kubernetes.io/name: mongo
      initContainers:
        # mongod refuses a key file that group or others can read; a Secret volume with fsGroup is group-readable.
        - name: keyfile
          image: mongo:7
          command: ["sh", "-c", "cp /keyfile-secret/keyfile /keyfile/keyfile && chmod 0400 /keyfile/keyfile"]
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          resources:
            requests: {cpu: 10m, memory: 16Mi}
            limits: {cpu: 100m, memory: 64Mi}
          volumeMounts:
            - {name: keyfile-secret, mountPath: /keyfile-secret, readOnly: true}
            - {name: keyfile, mountPath: /keyfile}
      containers:
        - name: mongo
          image: mongo:7
          args: ["--replSet", "rs0", "--bind_ip_all", "--keyFile", "/keyfile/keyfile"]
          ports:
            - name: mongodb
              containerPort: 27017
          env:
            - name: MONGO_INITDB_ROOT_USERNAME
              valueFrom:
                secretKeyRef: {name: inus-env, key: INUS_MONGO_USER}
            - name: MONGO_INITDB_ROOT_PASSWORD
              valueFrom:
                secretKeyRef: {name: inus-env, key: INUS_MONGO_PASSWORD}
          readinessProbe:
            exec:
              command: ["mongosh", "--quiet", "--eval", "db.adminCommand('ping').ok"]
            initialDelaySeconds: 5
            periodSeconds: 10
            timeoutSeconds: 5
          livenessProbe:
            tcpSocket:
              port: mongodb
            initialDelaySeconds: 30
            periodSeconds: 20
            failureThreshold: 6
          resources:
            requests: {cpu: 500m, memory: 1Gi}
            limits: {cpu: "2", memory: 4Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - {name: data, mountPath: /data/db}
            - {name: configdb, mountPath: /data/configdb}
            - {name: keyfile, mountPath: /keyfile, readOnly: true}
            - {name: tmp, mountPath: /tmp}
      volumes:
        - name: keyfile-secret
          secret:
            secretName: inus-mongo-keyfile
            defaultMode: 0400
        - name: keyfile
          emptyDir:
            medium: Memory
            sizeLimit: 1Mi
        - name: configdb
          emptyDir: {}
        - name: tmp
          emptyDir: {}
  volumeClaimTemplates:
    - metadata:
        name: data
      spec:
        accessModes: ["ReadWriteOnce"]
        resources:
          requests:
            storage: 50Gi
---
# Initiates the replica set once the members answer; re-running it on an initiated set changes nothing.
apiVersion: batch/v1
kind: Job
metadata:
  name: mongo-rs-initiate
  labels:
    app.kubernetes.io/name: mongo-rs-initiate
spec:
  backoffLimit: 30
  ttlSecondsAfterFinished: 86400
  template:
    metadata:
      labels:
        app.kubernetes.io/name: mongo-rs-initiate
    spec:
      restartPolicy: OnFailure
      enableServiceLinks: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 999
        runAsGroup: 999
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: rs-initiate
          image: mongo:7
          command:
            - sh
            - -c
            - >-
              mongosh --quiet --host mongo-0.mongo --username "$MONGO_USER" --password "$MONGO_PASSWORD"
              --authenticationDatabase admin --eval '
              try { rs.status(); print("replica set rs0 already initiated"); }
              catch (e) {
                if (e.codeName !== "NotYetInitialized") { throw e; }
                rs.initiate({_id: "rs0", members: [
                  {_id: 0, host: "mongo-0.mongo:27017"},
                  {_id: 1, host: "mongo-1.mongo:27017"},
                  {_id: 2, host: "mongo-2.mongo:27017"}]});
                print("replica set rs0 initiated");
              }'
          env:
            - name: HOME
              value: /tmp
            - name: MONGO_USER
              valueFrom:
                secretKeyRef: {name: inus-env, key: INUS_MONGO_USER}
            - name: MONGO_PASSWORD
              valueFrom:
                secretKeyRef: {name: inus-env, key: INUS_MONGO_PASSWORD}
          resources:
            requests: {cpu: 50m, memory: 64Mi}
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
